"""lerobot-orpa-pipeline: demos -> base ACT -> corrective dataset -> ORPA (+ act_ik) -> benchmark, in one command.

    lerobot-orpa-pipeline                                  # state tier, cube transfer, CPU (make demo)
    lerobot-orpa-pipeline --quick=true                     # tiny sizes, a few minutes (make quick-demo, CI)
    lerobot-orpa-pipeline --tier=vision --quick=true       # the vision tier as a smoke test
    lerobot-orpa-pipeline --demos.root=<dataset> --act.path=<ACT checkpoint>   # bring your own

Each stage runs the real CLI in a subprocess; a stage whose output is complete is skipped. See docs/pipeline.md.
"""

from lerobot.configs import parser

from lerobot_orpa.errors import run_cli
from lerobot_orpa.pipeline.config import PipelineConfig
from lerobot_orpa.pipeline.run import pipeline


@parser.wrap()
def _cli(cfg: PipelineConfig) -> dict[str, str]:
    return pipeline(cfg)


def main() -> None:
    run_cli("lerobot-orpa-pipeline", _cli)


if __name__ == "__main__":
    main()
