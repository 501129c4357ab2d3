"""The one capability decision (navigator/scorers/capability.py): both answers of each
decision with the probes replaced, the probes' parsing, and the CUDA path on a CPU."""

from __future__ import annotations

import contextlib
import types
from pathlib import Path

import pytest
import torch
from clipnav.navigator.scorers import capability
from clipnav.navigator.scorers.capability import (
    EMULATED,
    CpuCapabilities,
    CudaDevice,
    PrecisionChoice,
    ThreadChoice,
    auto_inference_precision,
    auto_threads,
    auto_training_precision,
    thread_count,
)

AMX = CpuCapabilities(True, True, ("amx_bf16",), "Intel Xeon", ("avx2", "amx_bf16"))
AVX2 = CpuCapabilities(False, True, (), "AMD EPYC", ("avx2", "fma"))
AVX2_NO_INT8 = CpuCapabilities(False, False, (), "old", ("avx2",))


# -- precision: both answers --------------------------------------------------------------
@pytest.mark.parametrize(
    ("cpu", "want"),
    [
        (AMX, PrecisionChoice("bf16", "auto: bf16 is native on this CPU (amx_bf16)")),
        (AVX2, PrecisionChoice("fp32", f"auto: {EMULATED}")),
    ],
)
def test_both_answers_of_auto_through_the_probe(
    monkeypatch: pytest.MonkeyPatch, cpu: CpuCapabilities, want: PrecisionChoice
) -> None:
    monkeypatch.setattr(capability, "probe_cpu", lambda: cpu)
    assert auto_inference_precision("cpu") == want
    assert auto_training_precision("cpu") == want
    assert EMULATED == "bf16 is emulated on this CPU (no AMX-BF16 / AVX512-BF16)"


def test_int8_is_never_auto_until_the_flag_is_flipped(monkeypatch: pytest.MonkeyPatch) -> None:
    assert capability.int8_is_auto(AVX2) is False
    assert auto_inference_precision("cpu", AVX2).precision == "fp32"
    monkeypatch.setattr(capability, "int8_is_auto", lambda cpu: True)  # the one place to flip
    assert auto_inference_precision("cpu", AVX2) == PrecisionChoice(
        "int8", f"auto: {EMULATED}; int8 measured to agree with fp32"
    )
    assert auto_inference_precision("cpu", AVX2_NO_INT8).precision == "fp32"  # no engine
    assert auto_inference_precision("cpu", AMX).precision == "bf16"  # native bf16 first
    assert auto_training_precision("cpu", AVX2).precision == "fp32"  # int8 never trains


def test_other_devices_run_fp32() -> None:
    assert auto_inference_precision("meta").precision == "fp32"
    assert auto_training_precision("mps").reason == "auto: fp32 is the only precision on mps"


# -- the CUDA path, tested on a CPU with the CUDA probes replaced ------------------------
@pytest.mark.parametrize(("supported", "want"), [(True, "bf16"), (False, "fp32")])
def test_cuda_auto_follows_the_devices_bf16(
    monkeypatch: pytest.MonkeyPatch, supported: bool, want: str
) -> None:
    monkeypatch.setattr(capability, "cuda_bf16", lambda device: supported)
    monkeypatch.setattr(capability, "probe_cpu", lambda: pytest.fail("the CPU is not asked"))
    assert auto_inference_precision("cuda:1").precision == want
    assert auto_training_precision("cuda:1").precision == want


def test_cuda_bf16_asks_torch_for_the_device(monkeypatch: pytest.MonkeyPatch) -> None:
    current: list[int | None] = [None]

    @contextlib.contextmanager
    def device(i: int):  # type: ignore[no-untyped-def]
        current[0] = i
        yield

    monkeypatch.setattr(torch.cuda, "device", device)
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda *a, **k: current[0] != 1)
    assert capability.cuda_bf16("cuda") is True  # the current device: no switch
    assert capability.cuda_bf16("cuda:0") is True
    assert capability.cuda_bf16("cuda:1") is False


def test_probe_cuda_lists_each_device(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert capability.probe_cuda() == ()
    props = {0: ("NVIDIA H100", 80 * 2**30), 1: ("Tesla T4", 16 * 2**30)}
    current = [0]

    @contextlib.contextmanager
    def device(i: int):  # type: ignore[no-untyped-def]
        current[0] = i
        yield

    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 2)
    monkeypatch.setattr(
        torch.cuda,
        "get_device_properties",
        lambda i: types.SimpleNamespace(name=props[i][0], total_memory=props[i][1]),
    )
    monkeypatch.setattr(torch.cuda, "device", device)
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda *a, **k: current[0] == 0)
    assert capability.probe_cuda() == (
        CudaDevice(0, "NVIDIA H100", 80.0, True),
        CudaDevice(1, "Tesla T4", 16.0, False),
    )


# -- the CPU probe ------------------------------------------------------------------------
X86_CPUINFO = """processor\t: 0
vendor_id\t: GenuineIntel
model name\t: Intel(R) Xeon(R) Platinum 8480+
flags\t\t: fpu sse2 avx2 fma avx512f avx512_bf16 amx_bf16 amx_tile amx_int8

processor\t: 1
model name\t: Intel(R) Xeon(R) Platinum 8480+
flags\t\t: fpu sse2
"""
ARM_CPUINFO = """processor\t: 0
BogoMIPS\t: 50.00
Features\t: fp asimd evtstrm aes sve bf16 i8mm
CPU implementer\t: 0x41
"""


def test_cpuinfo_model_and_flags(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    info = tmp_path / "cpuinfo"
    monkeypatch.setattr(capability, "CPUINFO", info)
    info.write_text(X86_CPUINFO)
    assert capability._cpuinfo() == (
        "Intel(R) Xeon(R) Platinum 8480+",
        ("avx2", "fma", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16", "amx_int8"),
    )
    info.write_text(ARM_CPUINFO)
    assert capability._cpuinfo() == ("", ("asimd", "sve", "bf16", "i8mm"))
    info.unlink()
    assert capability._cpuinfo() == ("", ())


def test_the_probe_describes_this_cpu() -> None:
    cpu = capability.probe_cpu()
    assert capability.probe_cpu() is cpu  # asked once per process
    assert cpu.model and set(cpu.flags) <= set(capability.NOTABLE_FLAGS)
    assert cpu.bf16_note == (
        f"native ({', '.join(cpu.features)})"
        if cpu.native_bf16_matmul
        else "emulated (no AMX-BF16 / AVX512-BF16)"
    )


# -- threads ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "want"), [("150000 100000\n", 1.5), ("max 100000\n", None), ("200000 100000", 2.0)]
)
def test_cgroup_v2_quota(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, text: str, want: float | None
) -> None:
    (tmp_path / "cpu.max").write_text(text)
    monkeypatch.setattr(capability, "CGROUP_V2_MAX", tmp_path / "cpu.max")
    assert capability.cgroup_cpu_limit() == want


def test_cgroup_v1_quota(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(capability, "CGROUP_V2_MAX", tmp_path / "absent")
    monkeypatch.setattr(capability, "CGROUP_V1_QUOTA", tmp_path / "quota")
    monkeypatch.setattr(capability, "CGROUP_V1_PERIOD", tmp_path / "period")
    assert capability.cgroup_cpu_limit() is None
    (tmp_path / "quota").write_text("-1\n")
    (tmp_path / "period").write_text("100000\n")
    assert capability.cgroup_cpu_limit() is None  # -1: no quota
    (tmp_path / "quota").write_text("300000\n")
    assert capability.cgroup_cpu_limit() == 3.0


def test_usable_cpus_are_the_affinity_capped_by_the_quota(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(capability.os, "sched_getaffinity", lambda pid: set(range(8)))
    monkeypatch.setattr(capability, "cgroup_cpu_limit", lambda: 2.5)
    assert capability.usable_cpus() == (3, "cgroup quota 2.5 CPUs of 8")
    monkeypatch.setattr(capability, "cgroup_cpu_limit", lambda: None)
    assert capability.usable_cpus() == (8, "8 in the affinity mask")


def test_auto_threads_is_the_smaller_of_physical_and_usable(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(capability, "usable_cpus", lambda: (2, "cgroup quota 2 CPUs of 64"))
    monkeypatch.setattr(capability, "physical_cores", lambda: 32)
    assert auto_threads() == ThreadChoice(
        2, "auto: 32 physical cores, 2 usable CPUs (cgroup quota 2 CPUs of 64)"
    )
    monkeypatch.setattr(capability, "usable_cpus", lambda: (16, "16 in the affinity mask"))
    monkeypatch.setattr(capability, "physical_cores", lambda: 8)  # 16 = 8 cores x 2 (SMT)
    assert auto_threads().threads == 8
    monkeypatch.setattr(capability, "physical_cores", lambda: None)
    assert auto_threads().threads == 16
    assert thread_count(3) == ThreadChoice(3, "asked for")
    assert thread_count(None) == auto_threads()


def test_other_cpu_use_sees_a_busy_process():
    import subprocess
    import sys
    import time

    spin = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        assert capability.other_cpu_use(1.0) >= 0.6  # the spinning child: about one CPU
    finally:
        spin.kill()
        spin.wait()


def test_busy_warning_speaks_from_half_a_cpu():
    assert capability.busy_warning(0.4, 2) is None
    line = capability.busy_warning(1.0, 2)
    assert line is not None and "\n" not in line
    assert line.startswith("other processes keep 1.0 of the ") and line.endswith("idle cores")
