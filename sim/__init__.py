"""interseg: sim package — the pybullet twin.

- :mod:`sim.scene`: the scene's types (camera, objects) and where its models are;
  :mod:`sim.scene_file` reads, checks and writes scene files (YAML);
  :mod:`sim.random_scenes` lays out random hard-case scenes from the models of a folder
  (:mod:`sim.models`: what is read from a model itself).
- :mod:`sim.twin`: :class:`sim.twin.Twin`, a table, objects, a Franka Panda pusher, a head
  camera (RGB-D, optional stereo pair) and a wrist force-torque sensor, implementing the
  :mod:`hw.interfaces` protocols; its settings :mod:`sim.twin_config`, its parts
  :mod:`sim.head` (camera), :mod:`sim.arm` (arm and force-torque sensor), :mod:`sim.panda`
  (the robot's joints, IK/FK, move profiles), :mod:`sim.bodies` (loading the table's objects).
- :mod:`sim.stereo`: depth from a rectified pair with OpenCV SGBM.
- :mod:`sim.node`: the twin's own bus services (``sim/ground_truth``, ``sim/reset``).

Importing this package imports nothing heavy; pybullet loads with :mod:`sim.twin`. The
modules are imported by their own names; the package exports them, nothing else.
"""

__all__ = [
    "arm",
    "bodies",
    "head",
    "models",
    "node",
    "panda",
    "random_scenes",
    "scene",
    "scene_file",
    "stereo",
    "twin",
    "twin_config",
]
