"""HIVEMind: the robot-side software of a team of RWI Magellan robots.

This package is robot code. It runs unchanged on a real robot and on the
testbed because it reaches the world only through devices chosen by URL
(``hivemind.drivers``): a serial base, a camera, a network and a clock. It
never imports the testbed (``hil``), the firmware emulator (``firmware_emu``)
or pybullet; ``tests/test_layering.py`` enforces that.
"""

__version__ = "0.1.0"
