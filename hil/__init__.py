"""The HIVEMind hardware-in-the-loop testbed.

Layers, bottom up:

* ``hil.worldfile``  -- world description files: load, validate, report errors.
* ``hil.geometry``   -- corridors and landmarks to wall segments (pure maths).
* ``hil.magellan``   -- the Magellan body: drive model, odometry, battery.
* ``hil.sensors``    -- camera, sonar ring and bumper models.
* ``hil.world``      -- ``World``: one pybullet client owning bodies and sensors.
* ``hil.viewer``     -- meshcat viewer of the ground truth.
* ``hil.commands``   -- the ``hil`` CLI subcommands.
"""

__version__ = "0.1.0"
