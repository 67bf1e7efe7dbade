"""The machine a measurement ran on, named the same way by the report, the study's results file and the
benchmarks: machines differ by several times in speed, so every timing names its CPU."""

from __future__ import annotations

import functools
import os
import platform
from pathlib import Path


@functools.cache
def cpu_model() -> str:
    """The CPU's model name (``model name`` of ``/proc/cpuinfo`` on Linux, ``AMD EPYC 9B45`` say), else what
    :func:`platform.processor` knows (an architecture such as ``x86_64`` at least)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def cpu_summary() -> str:
    """The CPU model and the logical CPUs this process may use (``AMD EPYC 9B45, 2 logical CPUs``)."""
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{cpu_model()}, {n} logical CPU{'s' if n != 1 else ''}"
