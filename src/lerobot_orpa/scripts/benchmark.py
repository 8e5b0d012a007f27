"""lerobot-orpa-benchmark: the paper's Table II as one command (see docs/benchmark.md).

lerobot-orpa-benchmark --config_path=configs/benchmark/state.yaml [--quick=true] [--output_dir=...]
"""

from pathlib import Path

from lerobot.configs import parser

from lerobot_orpa.benchmark.config import BenchmarkConfig
from lerobot_orpa.benchmark.run import run_benchmark
from lerobot_orpa.errors import run_cli


@parser.wrap()
def _cli(cfg: BenchmarkConfig) -> Path:
    return run_benchmark(cfg)


def main() -> None:
    run_cli("lerobot-orpa-benchmark", _cli)


if __name__ == "__main__":
    main()
