"""The world: scenes, robot, rendering, physics, control and navigable space."""

import os as _os

if _os.environ.get("MUJOCO_GL", "").strip().lower() == "osmesa":
    # mujoco's import loads libOSMesa, and Mesa's libLLVM with it: what carries its own
    # LLVM loads first (clipnav.sim.gl.LLVM_FIRST)
    from clipnav.sim.gl import load_llvm_users_first as _load_llvm_users_first

    _load_llvm_users_first()
