"""lerobot-orpa-benchmark: the paper's Table II as one command (see docs/benchmark.md).

    lerobot-orpa-benchmark --config_path=configs/benchmark/state.yaml [--quick=true] [--output_dir=...]
"""

from lerobot.configs import parser

from lerobot_orpa.benchmark.config import BenchmarkConfig


@parser.wrap()
def _cli(cfg: BenchmarkConfig):
    from lerobot_orpa.benchmark.run import run_benchmark

    return run_benchmark(cfg)


def main() -> None:
    try:
        _cli()
    except (ValueError, FileExistsError, FileNotFoundError) as e:
        raise SystemExit(f"lerobot-orpa-benchmark: error: {e}") from e


if __name__ == "__main__":
    main()
