"""``python -m shadelab.kernels.warm``: compile the light passes of the models given on standard input (a
JSON list of ``[family, options, params, dtype, lights, whole]``; ``whole``: the shade frame too) into
the disk cache, one after another.

The worker process of :func:`shadelab.kernels.precompile`.
"""

from __future__ import annotations

import json
import sys


def main() -> int:
    from shadelab.kernels import _compile_shade

    for spec in json.loads(sys.stdin.read() or "[]"):
        _compile_shade(spec)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
