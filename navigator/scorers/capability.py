"""What this machine offers, and every default decided from it: one place, used by CLIP
inference (:mod:`navigator.scorers.precision`), grounder training
(:mod:`tools.grounding.train`), `clipnav bench` and `clipnav doctor`.

Probes (each asked once per process; tests replace them with ``monkeypatch``):

- :func:`probe_cpu`: the CPU's model and instruction-set flags, whether oneDNN runs bf16
  matmuls natively (AMX-BF16 or AVX-512-BF16) or emulates them, whether torch has an int8
  quantised-linear engine;
- :func:`probe_cuda`: CUDA devices and whether each supports bf16;
- :func:`usable_cpus`, :func:`physical_cores`: the CPUs this process may run on (its
  affinity, capped by a cgroup CPU quota) and the physical cores.

Decisions (each a value with the one-line reason that run cards and results record):

- :func:`auto_inference_precision`: what CLIP inference at ``auto`` runs: ``bf16`` on a CUDA
  device that supports it and on a CPU with native bf16; else ``int8`` where
  :func:`int8_is_auto` says so (never, today); else ``fp32``;
- :func:`auto_training_precision`: what grounder training at ``auto`` runs: ``bf16`` only
  where native, else ``fp32`` (emulated bf16 trains several times slower than fp32);
- :func:`auto_threads`: torch CPU threads when none are given: the smaller of the physical
  cores and the usable CPUs (torch's own default ignores cgroup quotas).
"""

from __future__ import annotations

import functools
import math
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path

BF16_FEATURES: tuple[str, ...] = ("amx_bf16", "avx512_bf16")
"""torch.cpu.get_capabilities() names of the instructions that run bf16 matmuls natively."""
NOTABLE_FLAGS: tuple[str, ...] = (
    "avx2",
    "fma",
    "avx512f",
    "avx512_vnni",
    "avx512_bf16",
    "avx_vnni",
    "amx_tile",
    "amx_bf16",
    "amx_int8",
    "asimd",
    "sve",
    "bf16",
    "i8mm",
)
"""The /proc/cpuinfo flags reported (x86 and Arm names): those that decide a CPU's speed at
fp32, bf16 and int8."""
TORCH_NAMES = {"fma": "fma3", "avx512f": "avx512_f"}
"""torch.cpu.get_capabilities() names of the flags whose /proc/cpuinfo name differs."""
EMULATED = "bf16 is emulated on this CPU (no AMX-BF16 / AVX512-BF16)"
CPUINFO = Path("/proc/cpuinfo")
CGROUP_V2_MAX = Path("/sys/fs/cgroup/cpu.max")
CGROUP_V1_QUOTA = Path("/sys/fs/cgroup/cpu/cpu.cfs_quota_us")
CGROUP_V1_PERIOD = Path("/sys/fs/cgroup/cpu/cpu.cfs_period_us")


@dataclass(frozen=True)
class CpuCapabilities:
    """What the CPU offers torch.

    native_bf16_matmul: oneDNN runs bf16 matmuls in hardware (AMX-BF16 or AVX-512-BF16),
    not by emulation. int8_quantized_linear: torch has a quantised-linear engine here
    (fbgemm / onednn / x86). features: the instruction-set names that made bf16 native
    (of :data:`BF16_FEATURES`). model: the CPU's name. flags: the :data:`NOTABLE_FLAGS` it
    has (reports).
    """

    native_bf16_matmul: bool
    int8_quantized_linear: bool
    features: tuple[str, ...] = ()
    model: str = ""
    flags: tuple[str, ...] = ()

    @property
    def bf16_note(self) -> str:
        """How bf16 runs: native (and by which instructions), or emulated."""
        if self.native_bf16_matmul:
            return f"native ({', '.join(self.features) or 'oneDNN'})"
        return "emulated (no AMX-BF16 / AVX512-BF16)"

    @property
    def bf16_reason(self) -> str:
        """Why ``auto`` does or does not run bf16 here."""
        if self.native_bf16_matmul:
            return f"bf16 is native on this CPU ({', '.join(self.features) or 'oneDNN'})"
        return EMULATED


@dataclass(frozen=True)
class CudaDevice:
    """One CUDA device: its index, name, memory (GiB) and whether it supports bf16."""

    index: int
    name: str
    memory_gib: float
    bf16: bool


@dataclass(frozen=True)
class PrecisionChoice:
    """A resolved precision (``fp32``, ``bf16``, ``int8``) and why it was chosen."""

    precision: str
    reason: str


@dataclass(frozen=True)
class ThreadChoice:
    """A torch CPU thread count and why."""

    threads: int
    reason: str


def _cpuinfo() -> tuple[str, tuple[str, ...]]:
    """(model name, notable flags) from /proc/cpuinfo; ("", ()) where it is unreadable."""
    try:
        text = CPUINFO.read_text()
    except OSError:
        return "", ()
    model, flags = "", set[str]()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip().lower()
        if key in ("model name", "cpu model", "hardware") and not model:
            model = value.strip()
        elif key in ("flags", "features") and not flags:
            flags = set(value.split())
    return model, tuple(f for f in NOTABLE_FLAGS if f in flags)


@functools.cache
def probe_cpu() -> CpuCapabilities:
    """Ask /proc/cpuinfo and torch / oneDNN what this CPU offers (once per process).

    bf16 is native when oneDNN is built in and reports bf16 support, and the CPU has
    AMX-BF16 or AVX-512-BF16 (``torch.cpu.get_capabilities``): oneDNN's own check also
    accepts plain AVX-512, where it emulates bf16 at no gain.
    """
    import torch

    caps = torch.cpu.get_capabilities()
    features = tuple(f for f in BF16_FEATURES if caps.get(f))
    onednn_bf16 = bool(
        torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported()
    )
    engines = set(torch.backends.quantized.supported_engines) - {"none"}
    model, flags = _cpuinfo()
    if not flags:  # no /proc/cpuinfo (macOS): torch's names of the same flags
        flags = tuple(f for f in NOTABLE_FLAGS if caps.get(TORCH_NAMES.get(f, f)))
    return CpuCapabilities(
        native_bf16_matmul=onednn_bf16 and bool(features),
        int8_quantized_linear=bool(engines),
        features=features,
        model=model or str(caps.get("cpu_name", "")) or platform.processor() or "unknown",
        flags=flags,
    )


def probe_cuda() -> tuple[CudaDevice, ...]:
    """The CUDA devices torch sees (none without a GPU or a CUDA build of torch)."""
    import torch

    if not torch.cuda.is_available():
        return ()
    out = []
    for i in range(torch.cuda.device_count()):
        props = torch.cuda.get_device_properties(i)
        with torch.cuda.device(i):
            bf16 = bool(torch.cuda.is_bf16_supported())
        out.append(CudaDevice(i, str(props.name), round(props.total_memory / 2**30, 1), bf16))
    return tuple(out)


def cuda_bf16(device: str) -> bool:
    """Whether CUDA ``device`` ("cuda", "cuda:1") supports bf16."""
    import torch

    dev = torch.device(device)
    if dev.index is None:
        return bool(torch.cuda.is_bf16_supported())
    with torch.cuda.device(dev.index):
        return bool(torch.cuda.is_bf16_supported())


def _read_int(path: Path) -> int | None:
    try:
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


def cgroup_cpu_limit() -> float | None:
    """CPUs a cgroup quota allows (quota / period; v2 ``cpu.max``, else v1), None if none."""
    try:
        quota, period = CGROUP_V2_MAX.read_text().split()[:2]
        return None if quota == "max" else int(quota) / int(period)
    except (OSError, ValueError):
        pass
    q, p = _read_int(CGROUP_V1_QUOTA), _read_int(CGROUP_V1_PERIOD)
    if q is None or p is None or q <= 0 or p <= 0:
        return None
    return q / p


def usable_cpus() -> tuple[int, str]:
    """(CPUs this process may use, how that was found): its affinity mask, capped by a
    cgroup CPU quota rounded up."""
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        affinity = os.cpu_count() or 1
    limit = cgroup_cpu_limit()
    if limit is not None and math.ceil(limit) < affinity:
        return max(1, math.ceil(limit)), f"cgroup quota {limit:g} CPUs of {affinity}"
    return affinity, f"{affinity} in the affinity mask"


def other_cpu_use(window: float = 0.3) -> float:
    """CPUs' worth of work that other processes did over the next ``window`` seconds
    (the machine's busy time less this process's): how busy the cores are before a long
    run starts."""
    import psutil

    me = psutil.Process()

    def busy() -> float:
        t = psutil.cpu_times()
        return float(sum(t) - t.idle - getattr(t, "iowait", 0.0))

    def mine() -> float:
        t = me.cpu_times()
        return float(t.user + t.system)

    b0, m0, t0 = busy(), mine(), time.monotonic()
    time.sleep(window)
    b1, m1, t1 = busy(), mine(), time.monotonic()
    return max(0.0, ((b1 - b0) - (m1 - m0)) / max(t1 - t0, 1e-6))


BUSY_CPUS = 0.5
"""Other processes' CPU use (CPUs) from which :func:`busy_warning` speaks."""


def busy_warning(others: float, threads: int) -> str | None:
    """One line when other processes keep ``others`` CPUs busy (>= :data:`BUSY_CPUS`)
    beside a run of ``threads`` torch threads, else None: torch's threads wait on each
    other, and one that shares its core with another process stalls every step."""
    if others < BUSY_CPUS:
        return None
    usable, _ = usable_cpus()
    return (
        f"other processes keep {others:.1f} of the {usable} usable CPUs busy; with {threads} "
        "torch threads each step may be many times slower (4.8 s against 0.5 s a training "
        "step, measured on a 2-core AMD EPYC with one evaluation beside it): run it on idle "
        "cores"
    )


def physical_cores() -> int | None:
    """Physical cores of the machine (psutil), None where it cannot tell."""
    import psutil

    n = psutil.cpu_count(logical=False)
    return int(n) if n else None


def auto_threads() -> ThreadChoice:
    """Torch CPU threads when none are given: min(physical cores, usable CPUs)."""
    usable, how = usable_cpus()
    physical = physical_cores()
    threads = min(usable, physical) if physical else usable
    return ThreadChoice(
        threads, f"auto: {physical or '?'} physical cores, {usable} usable CPUs ({how})"
    )


def thread_count(requested: int | None) -> ThreadChoice:
    """``requested`` threads as asked, or :func:`auto_threads` for None."""
    if requested is not None:
        return ThreadChoice(requested, "asked for")
    return auto_threads()


def int8_is_auto(cpu: CpuCapabilities) -> bool:
    """Whether CLIP inference at ``auto`` runs int8 on ``cpu`` (one without native bf16).

    The place to flip it: ``auto`` may pick int8 only where, on a trained grounder, it
    agrees with fp32 on >= 99 % of chosen views and navigation SR holds within the
    run-to-run interval. Measured on an AVX2-only AMD EPYC with the recipe's model
    (docs/MACHINES.md, ``benchmarks/bench_int8_grounder.py``): 98.3-98.4 % agreement and
    no faster than fp32, so this returns False and ``auto`` stays fp32.
    """
    return False


def auto_inference_precision(
    device: str = "cpu", cpu: CpuCapabilities | None = None
) -> PrecisionChoice:
    """What CLIP inference at ``auto`` runs on ``device`` (``cpu``: this CPU, probed if
    not given)."""
    kind = device.split(":")[0]
    if kind == "cuda":
        if cuda_bf16(device):
            return PrecisionChoice("bf16", f"auto: {device} supports bf16 (autocast)")
        return PrecisionChoice("fp32", f"auto: {device} does not support bf16")
    if kind != "cpu":
        return PrecisionChoice("fp32", f"auto: fp32 is the only precision on {device}")
    cpu = cpu if cpu is not None else probe_cpu()
    if cpu.native_bf16_matmul:
        return PrecisionChoice("bf16", f"auto: {cpu.bf16_reason}")
    if cpu.int8_quantized_linear and int8_is_auto(cpu):
        return PrecisionChoice("int8", f"auto: {EMULATED}; int8 measured to agree with fp32")
    return PrecisionChoice("fp32", f"auto: {EMULATED}")


def auto_training_precision(
    device: str = "cpu", cpu: CpuCapabilities | None = None
) -> PrecisionChoice:
    """What grounder training at ``auto`` runs: bf16 autocast only where it is native
    (the CPU's AMX / AVX-512-BF16, or a CUDA device with bf16), else fp32."""
    if device.split(":")[0] == "cuda":
        return auto_inference_precision(device)
    if device != "cpu":
        return PrecisionChoice("fp32", f"auto: fp32 is the only precision on {device}")
    cpu = cpu if cpu is not None else probe_cpu()
    precision = "bf16" if cpu.native_bf16_matmul else "fp32"
    return PrecisionChoice(precision, f"auto: {cpu.bf16_reason}")
