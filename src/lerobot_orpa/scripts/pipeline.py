"""lerobot-orpa-pipeline: demos -> base ACT -> corrective dataset -> ORPA (+ act_ik) -> benchmark, in one command.

    lerobot-orpa-pipeline                                  # state tier, cube transfer, CPU (make demo)
    lerobot-orpa-pipeline --quick=true                     # tiny sizes, a few minutes (make quick-demo, CI)
    lerobot-orpa-pipeline --tier=vision --quick=true       # the vision tier as a smoke test
    lerobot-orpa-pipeline --demos.root=<dataset> --act.path=<ACT checkpoint>   # bring your own

Each stage runs the real CLI in a subprocess; a stage whose output is complete is skipped. See docs/pipeline.md.
"""

from pathlib import Path

from lerobot.configs import parser

from lerobot_orpa.pipeline.config import PipelineConfig, resolve, validate
from lerobot_orpa.pipeline.run import StageError, run_pipeline
from lerobot_orpa.pipeline.stages import build


def pipeline(cfg: PipelineConfig) -> dict[str, str]:
    validate(cfg)
    cfg = resolve(cfg)
    print(f"ORPA pipeline: {cfg.task}, {cfg.tier} tier{' (quick)' if cfg.quick else ''} -> {cfg.out}", flush=True)
    done = run_pipeline(cfg, build(cfg))
    bench = cfg.out / "benchmark"
    if "benchmark" in done:
        report(bench, print_table=done["benchmark"] == "skipped")
    return done


def report(bench: Path, print_table: bool) -> None:
    """The benchmark's table (when it was not just printed), the results' paths and one video per method."""
    table = bench / "table.txt"
    if print_table and table.is_file():
        print("\n" + table.read_text(), end="")
    print(f"\nresults: {bench / 'results.json'}")
    for plot in sorted(bench.glob("*.png")):
        print(f"plot:    {plot}")
    # videos/<task>/<condition>/<method>/...: a failure condition's first episode of each method
    for method in sorted(p for p in bench.glob("videos/*/*/*") if p.parent.name != "none"):
        video = next(iter(sorted(method.rglob("*.mp4"))), None)
        if video is not None:
            print(f"video:   {video}")


@parser.wrap()
def _cli(cfg: PipelineConfig) -> dict[str, str]:
    return pipeline(cfg)


def main() -> None:
    try:
        _cli()
    except (ValueError, FileExistsError, StageError) as e:
        raise SystemExit(f"lerobot-orpa-pipeline: error: {e}") from e


if __name__ == "__main__":
    main()
