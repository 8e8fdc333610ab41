"""interseg: hw package — the devices: what every head, arm and force-torque sensor offers, the
real drivers, and the driver node that serves them on the bus (it imports only :mod:`bus`).

- :mod:`hw.interfaces` — the ``Head``, ``Arm`` and ``ForceTorque`` protocols.
- :mod:`hw.node` — the driver node: serves any head, arm(s) and force-torque sensor.
- Drivers: :mod:`hw.stereo` (OpenCV stereo head, :mod:`hw.calibration` its calibration files),
  :mod:`hw.realsense` (Intel RealSense), :mod:`hw.panda` (Franka Panda through panda-python),
  :mod:`hw.netft` (ATI Net F/T), :mod:`hw.replay` (recorded frames as a head).
- :mod:`hw.pcd` — PCL ``.pcd`` files with every field; :mod:`hw.fakes` — in-memory devices
  for tests and dry runs; :mod:`hw.stereo_synthetic` — a rendered stereo recording that the
  stereo head opens like a camera's.

The modules are imported by their own names (the drivers load their vendor libraries
lazily); the package exports them, nothing else.
"""

__all__ = [
    "calibration",
    "fakes",
    "interfaces",
    "netft",
    "node",
    "panda",
    "pcd",
    "realsense",
    "replay",
    "stereo",
    "stereo_synthetic",
]
