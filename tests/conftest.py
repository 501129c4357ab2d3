"""Test set-up: choose the offscreen GL backend before anything imports mujoco."""

from clipnav.sim import gl

gl.configure()
