"""`clipnav doctor` (tools/perf/doctor.py): every field a bug report needs, the defaults
this machine gets, the GL backends tried for real, no network when told to be offline."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import huggingface_hub.constants
import pytest
from clipnav.navigator.scorers import capability
from clipnav.sim import gl
from clipnav.tools.cli.main import main
from clipnav.tools.perf.doctor import doctor_report, format_doctor

from tests.offline import no_network, run_guarded

LINES = (
    "versions",
    "platform",
    "cpu",
    "cpu flags",
    "bf16",
    "int8 engines",
    "cpus",
    "threads",
    "precision auto, inference",
    "precision auto, training",
    "cuda",
    "gl",
    "clip weights ViT-B-32/laion2b_s34b_b79k (the default scorer's)",
    "hub https://huggingface.co",
    "caches",
    "env",
)


def offline(monkeypatch: pytest.MonkeyPatch, cache: Path) -> list[Any]:
    tried = no_network(monkeypatch)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", True)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_CACHE", str(cache))
    monkeypatch.setattr(huggingface_hub.constants, "ENDPOINT", "https://huggingface.co")
    return tried


def test_doctor_prints_every_field_and_exits_0(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    tried = offline(monkeypatch, tmp_path)
    assert main(["doctor"]) == 0
    out = capsys.readouterr().out
    fields = dict(line.split(": ", 1) for line in out.splitlines())
    assert tuple(fields) == LINES and tried == []
    for name in ("python", "clipnav", "torch", "mujoco", "open_clip", "rerun"):
        assert f"{name} " in fields["versions"]
    cpu = capability.probe_cpu()
    assert fields["cpu"] == cpu.model and fields["bf16"] == cpu.bf16_note
    inference = capability.auto_inference_precision()
    assert fields["precision auto, inference"] == f"{inference.precision} ({inference.reason})"
    # the GL backends were tried in subprocesses: what this machine renders with
    tried_gl = gl.try_backends()
    for name, renderer in tried_gl.items():
        assert (f"{name} renders ({renderer})" if renderer else f"{name} does not render") in (
            fields["gl"]
        )
    assert fields["gl"].startswith(f"clipnav uses {gl.configure()}")
    assert fields["clip weights ViT-B-32/laion2b_s34b_b79k (the default scorer's)"] == (
        "NOT FOUND; looked for hub repo laion/CLIP-ViT-B-32-laion2B-s34B-b79K "
        f"(open_clip_model.safetensors or open_clip_pytorch_model.bin) in {tmp_path}"
    )
    assert fields["hub https://huggingface.co"] == "not reachable (HF_HUB_OFFLINE is set)"
    assert f"hf_hub_cache {tmp_path}" in fields["caches"]
    assert "grounder out/grounder" in fields["caches"]
    monkeypatch.setenv("CLIPNAV_CACHE", str(tmp_path / "cn"))
    monkeypatch.setattr(gl, "try_backends", lambda *a: {})  # tried above
    r = doctor_report(grounder=tmp_path)
    assert r["caches"]["clipnav_navmaps"]["path"] == str(tmp_path / "cn" / "navmaps")
    assert r["env"]["CLIPNAV_CACHE"] == str(tmp_path / "cn")


def test_doctor_reports_the_decisions_of_the_probed_cpu(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    offline(monkeypatch, tmp_path)
    amx = capability.CpuCapabilities(True, True, ("amx_bf16",), "Xeon Y", ("avx512f", "amx_bf16"))
    monkeypatch.setattr(capability, "probe_cpu", lambda: amx)
    monkeypatch.setattr(gl, "try_backends", lambda *a: {"egl": None, "osmesa": "llvmpipe"})
    monkeypatch.setenv("MUJOCO_GL", "egl")
    assert main(["doctor", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r) == {
        "versions", "platform", "cpu", "precision", "cuda", "clip_weights", "caches", "env",
        "gl", "hub",
    }  # fmt: skip
    assert r["cpu"]["model"] == "Xeon Y" and r["cpu"]["flags"] == ["avx512f", "amx_bf16"]
    reason = "auto: bf16 is native on this CPU (amx_bf16)"
    assert r["precision"] == {
        "inference": {"precision": "bf16", "reason": reason},
        "training": {"precision": "bf16", "reason": reason},
    }
    assert r["gl"] == {"uses": "egl", "renders": {"egl": None, "osmesa": "llvmpipe"}}
    line = next(s for s in format_doctor(r).splitlines() if s.startswith("gl: "))
    assert line.startswith("gl: clipnav uses egl (WARNING: egl did not render: ")
    assert line.endswith("tried: egl does not render; osmesa renders (llvmpipe)")
    assert r["env"]["MUJOCO_GL"] == "egl" and r["hub"]["reachable"] is False


def test_cuda_devices_are_listed_with_their_precision(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The CUDA path, tested on a CPU: the CUDA probes are replaced."""
    offline(monkeypatch, tmp_path)
    gpu = capability.CudaDevice(0, "NVIDIA H100", 79.2, True)
    monkeypatch.setattr(capability, "probe_cuda", lambda: (gpu,))
    monkeypatch.setattr(capability, "cuda_bf16", lambda device: True)
    monkeypatch.setattr(gl, "try_backends", lambda *a: {"egl": "NVIDIA H100/PCIe"})
    r = doctor_report(grounder=tmp_path)
    assert r["cuda"]["devices"] == [
        {"index": 0, "name": "NVIDIA H100", "memory_gib": 79.2, "bf16": True}
    ]
    line = next(s for s in format_doctor(r).splitlines() if s.startswith("cuda: "))
    assert line.startswith(
        "cuda: cuda:0 NVIDIA H100 (79.2 GiB, bf16 yes); auto precision on cuda:0: bf16 "
        "(auto: cuda:0 supports bf16 (autocast))"
    )


@pytest.mark.parametrize("hub_offline", [True, False])
def test_the_doctor_command_imports_no_simulator_nor_open_clip(
    tmp_path: Path, hub_offline: bool
) -> None:
    """The real command, an empty home, no network: exit 0, every line; its process
    imports torch (the precision decision asks it) but neither mujoco (the GL backends
    render in probes of their own), open_clip nor the rest of the command modules, and
    connects only to ask the hub (not with HF_HUB_OFFLINE set). Its speed: docs/SPEED.md."""
    rc, output, seen = run_guarded(["doctor"], tmp_path, hub_offline)
    assert rc == 0, output
    fields = dict(line.split(": ", 1) for line in output.splitlines())
    assert tuple(fields) == LINES
    assert fields["caches"].startswith(f"hf_home {tmp_path / 'home' / 'hf'} (absent)")
    assert seen["heavy"] == ["torch"]
    assert seen["tried"] == ([] if hub_offline else [["huggingface.co", 443]])
    why = "HF_HUB_OFFLINE is set" if hub_offline else "no connection to huggingface.co:443"
    assert fields["hub https://huggingface.co"].startswith(f"not reachable ({why}")
