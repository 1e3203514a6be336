"""The TurtleBot circle task: MuJoCo model, dm_control domain, batched TorchRL env,
rewards, circle metrics, the policy observation, the Gymnasium face."""

import os

# Rendering stays off unless asked for (MUJOCO_GL=egl or osmesa): otherwise
# dm_control probes GLFW at import and warns on machines without a display.
# Here, before any module of this package imports dm_control.
os.environ.setdefault("MUJOCO_GL", "disable")
