"""One entry point for the evaluation scripts, as ``python3 -m benchmarks`` is for the benchmarks.

    python3 -m evaluation                  # every script, one line each (from its docstring)
    python3 -m evaluation NAME [ARGS...]   # run one, as python3 -m evaluation.NAME ARGS... does
"""

from __future__ import annotations

import sys
from pathlib import Path

from benchmarks.__main__ import main

if __name__ == "__main__":
    sys.exit(main(package="evaluation", folder=Path(__file__).resolve().parent))
