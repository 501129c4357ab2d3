"""`clipnav doctor`: what a bug report needs, and the defaults this machine gets.

Versions, the CPU and its flags, what ``auto`` picks for CLIP inference and for grounder
training (and why), torch threads, CUDA devices, the GL backends that render (each tried
in a subprocess, :func:`sim.gl.try_backends`), where the default CLIP weights are looked
for and whether they are there, whether the hub answers, the cache folders. Every probe is
bounded in time (GL probes and the hub's one connection attempt run at once), so it ends
in seconds; it never fails.
"""

from __future__ import annotations

import os
import platform
from concurrent.futures import ThreadPoolExecutor
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from clipnav.navigator.scorers import capability
from clipnav.navigator.scorers.clip_weights import (
    DEFAULT_MODEL,
    DEFAULT_PRETRAINED,
    URL_CACHE,
    find_cached,
    lookup,
    unreachable,
)
from clipnav.sim import gl
from clipnav.sim.output import cache_root

PACKAGES: tuple[tuple[str, str], ...] = (
    ("clipnav", "clipnav"),
    ("torch", "torch"),
    ("mujoco", "mujoco"),
    ("open_clip", "open-clip-torch"),
    ("rerun", "rerun-sdk"),
    ("huggingface_hub", "huggingface-hub"),
    ("numpy", "numpy"),
    ("ray", "ray"),
)
"""(name shown, distribution) of the versions reported."""
ENV_VARS: tuple[str, ...] = (
    "MUJOCO_GL",
    "PYOPENGL_PLATFORM",
    "HF_HOME",
    "HF_HUB_CACHE",
    "HF_HUB_OFFLINE",
    "HF_ENDPOINT",
    "CLIPNAV_CACHE",
    "XDG_CACHE_HOME",
    "OMP_NUM_THREADS",
    "CUDA_VISIBLE_DEVICES",
)
"""Environment variables that change what clipnav does."""
GL_TIMEOUT_S = 6.0
"""How long the GL probes may take, all together."""


def versions() -> dict[str, str]:
    """Python and the installed versions of :data:`PACKAGES` ("not installed" if absent)."""
    out = {"python": platform.python_version()}
    for name, dist in PACKAGES:
        try:
            out[name] = version(dist)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def cpu_section() -> dict[str, Any]:
    """The CPU, its flags, bf16 and int8 support, CPUs and threads."""
    import torch

    cpu = capability.probe_cpu()
    usable, how = capability.usable_cpus()
    threads = capability.auto_threads()
    engines = sorted(set(torch.backends.quantized.supported_engines) - {"none"})
    return {
        "model": cpu.model,
        "flags": list(cpu.flags),
        "bf16": cpu.bf16_note,
        "int8_engines": engines,
        "usable_cpus": usable,
        "usable_cpus_how": how,
        "physical_cores": capability.physical_cores(),
        "threads": threads.threads,
        "threads_reason": threads.reason,
    }


def cuda_section() -> dict[str, Any]:
    """torch's CUDA build and the devices it sees, with their auto inference precision."""
    import torch

    devices = capability.probe_cuda()
    out: dict[str, Any] = {
        "built_with": torch.version.cuda,
        "devices": [
            {"index": d.index, "name": d.name, "memory_gib": d.memory_gib, "bf16": d.bf16}
            for d in devices
        ],
    }
    if devices:
        choice = capability.auto_inference_precision("cuda:0")
        out["auto_precision"] = {"precision": choice.precision, "reason": choice.reason}
    return out


def precision_section() -> dict[str, Any]:
    """What ``auto`` picks on this CPU for CLIP inference and for grounder training."""
    inference = capability.auto_inference_precision("cpu")
    training = capability.auto_training_precision("cpu")
    return {
        "inference": {"precision": inference.precision, "reason": inference.reason},
        "training": {"precision": training.precision, "reason": training.reason},
    }


def weights_section(model: str, pretrained: str | None) -> dict[str, Any]:
    """Where ``model``'s weights ``pretrained`` are looked for and what was found."""
    look = lookup(model, pretrained, None)
    if look is None:
        return {"label": f"{model}/{pretrained}", "fetched": False}
    found = find_cached(look)
    return {
        "label": look.label,
        "fetched": True,
        "looked_for": look.wanted,
        "folders": [str(f) for f in look.folders],
        "found": [str(p) for p in found] if found else None,
    }


def cache_section(grounder: Path) -> dict[str, Any]:
    """The cache folders clipnav reads, each with whether it exists."""
    import huggingface_hub.constants
    import torch

    folders = {
        "hf_home": huggingface_hub.constants.HF_HOME,
        "hf_hub_cache": huggingface_hub.constants.HF_HUB_CACHE,
        "open_clip_url_cache": str(URL_CACHE.expanduser()),
        "torch_hub": torch.hub.get_dir(),
        "clipnav_navmaps": str(cache_root() / "navmaps"),
    }
    out: dict[str, Any] = {k: {"path": v, "exists": Path(v).is_dir()} for k, v in folders.items()}
    run = Path(grounder)
    out["grounder"] = {"path": str(run), "exists": (run / "model.pt").is_file()}
    return out


def doctor_report(
    model: str = DEFAULT_MODEL, pretrained: str | None = DEFAULT_PRETRAINED, grounder: Path = Path()
) -> dict[str, Any]:
    """Every section (see the module docstring); ``model`` / ``pretrained``: the CLIP
    looked for (the default scorer's), ``grounder``: the run `clipnav demo` falls back to."""
    import huggingface_hub.constants

    endpoint = huggingface_hub.constants.ENDPOINT
    with ThreadPoolExecutor(max_workers=2) as pool:  # both wait on I/O, not on this CPU
        gl_future = pool.submit(gl.try_backends, gl.BACKENDS, GL_TIMEOUT_S)
        hub_future = pool.submit(unreachable, endpoint)
        report: dict[str, Any] = {
            "versions": versions(),
            "platform": platform.platform(),
            "cpu": cpu_section(),
            "precision": precision_section(),
            "cuda": cuda_section(),
            "clip_weights": weights_section(model, pretrained),
            "caches": cache_section(grounder),
            "env": {k: os.environ.get(k) for k in ENV_VARS},
        }
        tried = gl_future.result()
        why = hub_future.result()
    report["gl"] = {"uses": os.environ.get("MUJOCO_GL"), "renders": tried}
    report["hub"] = {"endpoint": endpoint, "reachable": why is None, "why_not": why}
    return report


def _gl_line(g: dict[str, Any]) -> str:
    tried = "; ".join(
        f"{name} renders ({what})" if what else f"{name} does not render"
        for name, what in g["renders"].items()
    )
    uses = g["uses"] or "none"
    warn = "" if g["renders"].get(uses) else f" (WARNING: {uses} did not render: {gl.INSTALL_HINT})"
    return f"gl: clipnav uses {uses}{warn}; tried: {tried}"


def format_doctor(r: dict[str, Any]) -> str:
    """The printed report: one ``key: value`` line per item."""
    v, c, p, cuda, w = r["versions"], r["cpu"], r["precision"], r["cuda"], r["clip_weights"]
    devices = ", ".join(
        f"cuda:{d['index']} {d['name']} ({d['memory_gib']} GiB, bf16 "
        f"{'yes' if d['bf16'] else 'no'})"
        for d in cuda["devices"]
    )
    if cuda["devices"]:
        a = cuda["auto_precision"]
        devices += f"; auto precision on cuda:0: {a['precision']} ({a['reason']})"
    if w["fetched"]:
        found = ", ".join(w["found"]) if w["found"] else "NOT FOUND"
        weights = f"{found}; looked for {w['looked_for']} in {', '.join(w['folders'])}"
    else:
        weights = "nothing to fetch"
    hub = r["hub"]
    reach = "reachable" if hub["reachable"] else f"not reachable ({hub['why_not']})"
    caches = "; ".join(
        f"{k} {d['path']}{'' if d['exists'] else ' (absent)'}" for k, d in r["caches"].items()
    )
    env = ", ".join(f"{k}={val}" for k, val in r["env"].items() if val is not None) or "none set"
    lines = [
        "versions: " + ", ".join(f"{k} {val}" for k, val in v.items()),
        f"platform: {r['platform']}",
        f"cpu: {c['model']}",
        f"cpu flags: {', '.join(c['flags']) or 'none of note'} "
        f"(looked for {', '.join(capability.NOTABLE_FLAGS)})",
        f"bf16: {c['bf16']}",
        f"int8 engines: {', '.join(c['int8_engines']) or 'none'}",
        f"cpus: {c['usable_cpus']} usable ({c['usable_cpus_how']}), "
        f"{c['physical_cores']} physical cores",
        f"threads: {c['threads']} ({c['threads_reason']})",
        f"precision auto, inference: {p['inference']['precision']} ({p['inference']['reason']})",
        f"precision auto, training: {p['training']['precision']} ({p['training']['reason']})",
        f"cuda: {devices or 'no device'} (torch built with CUDA {cuda['built_with'] or 'none'})",
        _gl_line(r["gl"]),
        f"clip weights {w['label']} (the default scorer's): {weights}",
        f"hub {hub['endpoint']}: {reach}",
        f"caches: {caches}",
        f"env: {env}",
    ]
    return "\n".join(lines)
