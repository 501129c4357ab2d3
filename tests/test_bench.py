"""`clipnav bench` (tools/perf/) in a tiny configuration: rows and keys, not speed."""

from __future__ import annotations

import json
from pathlib import Path

import open_clip  # noqa: F401 - before any GL context: imported after one, it crashes
import pytest
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ConfigError
from clipnav.sim.scene import load_scene
from clipnav.tools.perf.floors import BenchConfig
from clipnav.tools.perf.report import bench_command

from tests.scenes import house_episodes, write_house
from tests.tiny_clip import TINY_CLIP_CONFIG


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = write_house(tmp_path_factory.mktemp("bench") / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        house_episodes(d, env.navmap)
    return d


def test_bench_runs_every_row_and_writes_json(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from clipnav.navigator.scorers import capability

    plain = capability.CpuCapabilities(False, True, (), "CPU without bf16", ("avx2",))
    monkeypatch.setattr(capability, "probe_cpu", lambda: plain)  # this process's rows
    model = tmp_path / "clipnav-tiny-bench.json"
    model.write_text(json.dumps(TINY_CLIP_CONFIG))
    cfg = BenchConfig(
        clip_model=str(model),
        width=32,
        height=32,
        repeats=2,
        episodes=1,
        episode_steps=2,
        precision_episodes=2,
        workers=2,
        memory_episodes=(1, 3),
        precision_renders=2,
    )
    out = tmp_path / "bench.json"
    assert bench_command(out, cfg, scene_dir=house) == 0
    printed = capsys.readouterr().out
    r = json.loads(out.read_text())
    assert set(r) == {
        "config", "machine", "render", "clip", "decision", "precision", "episodes",
        "episodes_by_precision", "memory",
    }  # fmt: skip
    assert set(r["render"]) >= {"clipnav_ms", "bare_ms", "ratio", "target"}
    assert r["render"]["revisit_bit_identical"] is True  # same pose, same bytes
    assert r["render"]["driven_return_offset_m"] <= 0.1 + 1e-6  # the reach tolerance
    assert set(r["clip"]) >= {"score_ms", "encode_ms", "preprocess_ms", "ratio", "target"}
    assert r["clip"]["image_cache_hits"] == 0  # distinct images: every call misses
    assert set(r["decision"]) >= {"decision_ms", "floor_ms", "overhead", "target"}
    for label in ("serial_1_thread", "serial_2_threads", "2_workers"):
        row = r["episodes"][label]
        assert row["episodes"] == row["ok"] == 1  # CLIP workers ran (no crash, no failure)
        assert row["episodes_per_hour"] > 0 and row["steady_episodes_per_hour"] > 0
    assert set(r["episodes"]["speedup"]) == {"wall", "steady"}
    prec = r["precision"]
    assert prec["weights"] == "clip:clipnav-tiny-bench/random" and prec["renders"] == 2
    assert set(prec["timings"]) == {"1_thread", "2_threads"}
    for rows in prec["timings"].values():
        assert set(rows) == {"fp32", "bf16", "int8"}
        assert all(row["ratio"] > 0 and row["floor_ms"] > 0 for row in rows.values())
    assert prec["fidelity"]["fp32"]["agreement"] == 1.0
    for p in ("bf16", "int8"):  # computed on the renders: close to fp32, not fp32 itself
        assert 0.99 < prec["fidelity"][p]["cosine_min"] < 1.0
        assert prec["fidelity"][p]["pairs"] == 2 * len(prec["phrases"])
    by_p = r["episodes_by_precision"]
    assert set(by_p) == {"fp32", "bf16", "int8"}
    assert all(row["ok"] == row["episodes"] == 2 for row in by_p.values())
    assert by_p["fp32"]["wall_vs_fp32"] == 1.0
    assert prec["auto"] == "fp32" and prec["emulated"] == ["bf16"]  # auto never picks it
    assert prec["auto_reason"] == "auto: bf16 is emulated on this CPU (no AMX-BF16 / AVX512-BF16)"
    assert "bf16 targets (bf16 is emulated on this CPU: auto runs fp32): ratio" in printed
    assert "  bf16 (emulated)        1" in printed and "  bf16 (emulated)   " in printed
    m = r["machine"]
    assert (m["cpu"], m["cpu_flags"], m["bf16"]) == (
        "CPU without bf16",
        ["avx2"],
        "emulated (no AMX-BF16 / AVX512-BF16)",
    )
    assert "CPU: CPU without bf16; flags avx2; bf16 emulated (no AMX-BF16 / AVX512-BF16)" in (
        printed
    )
    assert "CLIP score 4 views (ms)             fp32" in printed  # the precision it ran at
    assert "per precision, 2 episodes, serial, 2 threads" in printed
    mem = r["memory"]
    assert mem["episodes"] == [1, 3] and len(mem["rss_mb"]) == 2 and mem["statuses"]["ok"] == 3
    for ratio in (r["render"]["ratio"], r["clip"]["ratio"], 1 + r["decision"]["overhead"]):
        assert ratio > 0
    for row in ("render 4 cameras", "CLIP score 4 views", "decision: render + act", "memory"):
        assert row in printed
    assert f"wrote {out}" in printed


def test_bench_config_is_validated() -> None:
    with pytest.raises(ConfigError, match=r"memory_episodes must be \(N1, N2\)"):
        BenchConfig(memory_episodes=(5, 5))
    with pytest.raises(ConfigError, match=r"workers must be None or >= 1, got 0"):
        BenchConfig(workers=0)
    with pytest.raises(ConfigError, match="episode_steps and precision_episodes must be >= 1"):
        BenchConfig(precision_episodes=0)
    from clipnav.navigator.scorers import capability

    assert BenchConfig().worker_count == capability.usable_cpus()[0]  # no core count assumed
    assert BenchConfig(workers=3).worker_count == 3
    with pytest.raises(ConfigError, match="precisions must include 'fp32'"):
        BenchConfig(precisions=("bf16",))
    with pytest.raises(ConfigError, match="precisions must include 'fp32'"):
        BenchConfig(precisions=("fp32", "auto"))  # type: ignore[arg-type]
