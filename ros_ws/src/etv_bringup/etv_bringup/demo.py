"""``etv-demo`` (``make demo``): the paper's closed-loop scenario, recorded and summarised.

Runs ``etv-run --scenario paper --mode lockstep`` into
``bags/paper-lockstep-<YYYYmmdd-HHMMSS>/``, prints the metrics and writes the plots
into the bag's ``plots/`` folder.
"""

from __future__ import annotations

import sys

from etv_bringup.run import main as run_main
from etv_core.cli_exit import quiet_on_closed_pipe
from etv_core.text import plain


@quiet_on_closed_pipe
def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in args):
        print(plain(__doc__).strip())
        print("\nAny etv-run option may follow, e.g. etv-demo --seed 2 (etv-run --help).")
        return 0
    return run_main(["--scenario", "paper", "--mode", "lockstep"] + args)


if __name__ == "__main__":
    sys.exit(main())
