"""``python -m hawkswarm ARGS…``: the whole ``hawk`` command line in a Python process, which
knows the Python layers (``py:module:callable``). A multi-process run started from Python
starts its world and its agents this way, so each UAV's own process calls the user's Python.
"""

import sys

from . import _hawkswarm


def main() -> int:
    code, message = _hawkswarm.cli(sys.argv[1:])
    if message:
        kind = "error" if code == 2 else "runtime failure"
        print(f"hawk: {kind}: {message}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
