"""What a run's last bits depend on: the CPU and the numeric libraries, recorded in ``config.json``.

A seed is bit-identical only on the same platform (docs/agents.md, "Reproducibility"): the gradient
updates run MKL / oneDNN kernels chosen by CPU vendor and instruction set, and numpy dispatches its
float64 ``sin``, ``cos``, ``exp``, ``log``, ``arctan2`` and ``power`` loops to AVX2 or AVX-512
implementations that can round differently; OpenBLAS (numpy's ``@``) picks its kernel by CPU too.
Environment variables override these choices (:data:`KERNEL_ENV`; some machines set
``OPENBLAS_CORETYPE`` for every process). :func:`platform_record` is what a reader needs to know
whether a rerun can match a published run bit for bit.
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

ISA_FLAGS = ("avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl")
"""/proc/cpuinfo flags that change which kernels torch and numpy run."""

KERNEL_ENV = (
    "OPENBLAS_CORETYPE",
    "NPY_DISABLE_CPU_FEATURES",
    "NPY_ENABLE_CPU_FEATURES",
    "MKL_CBWR",
    "MKL_ENABLE_INSTRUCTIONS",
    "ATEN_CPU_CAPABILITY",
)
"""Environment variables that override the kernels OpenBLAS, numpy, MKL and torch pick."""


def cpu_model(cpuinfo: str) -> str:
    """The ``model name`` of ``/proc/cpuinfo`` text, else the platform's processor string."""
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "model name":
            return value.strip()
    return platform.processor() or platform.machine()


def isa_flags(cpuinfo: str) -> list[str]:
    """The :data:`ISA_FLAGS` the first CPU of ``/proc/cpuinfo`` text announces."""
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags":
            present = set(value.split())
            return [f for f in ISA_FLAGS if f in present]
    return []


def _read_cpuinfo() -> str:
    try:
        return Path("/proc/cpuinfo").read_text(encoding="utf-8")
    except OSError:  # not Linux
        return ""


def _version(module: str) -> str | None:
    try:
        return __import__(module).__version__
    except ImportError:
        return None


def platform_record() -> dict[str, Any]:
    """The CPU, its instruction-set flags, the versions of the numeric stack and the
    :data:`KERNEL_ENV` variables that are set, as a JSON dict."""
    cpuinfo = _read_cpuinfo()
    return {
        "cpu": cpu_model(cpuinfo),
        "isa": isa_flags(cpuinfo),
        "torch": torch.__version__,
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "numpy": np.__version__,
        "mujoco": _version("mujoco"),
        "python": platform.python_version(),
        "os": sys.platform,
        "kernel_env": {name: os.environ[name] for name in KERNEL_ENV if name in os.environ},
    }


def same_platform(a: dict[str, Any] | None, b: dict[str, Any] | None) -> bool:
    """Whether two records describe the same platform (unknown counts as different)."""
    return a is not None and b is not None and a == b
