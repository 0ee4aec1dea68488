"""The devices a robot process opens by URL, served from the world.

``rflex_base``     an emulated rFLEX base controller per robot on a pty (``firmware_emu``)
``camera_stream``  camera frames in shared memory, and MJPEG over HTTP on 127.0.0.1
``radio``          the radio medium: a UDP relay with loss, latency, range, partitions
``radio_models``   its packet-loss models (i.i.d., Gilbert-Elliott)
``sim_clock``      sim time in shared memory, and lockstep with the robots

This is the robot/world line: on hardware the same URLs name ``/dev/ttyS0``, ``v4l2:0``,
a UDP broadcast address and the system clock.
"""
