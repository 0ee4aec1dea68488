"""A run and its lifecycle.

``testbed``         ``Testbed``: the loop that steps the world and serves the devices
``supervisor``      the run's child processes (robots, console): start, watch, stop
``scenario``        scenario files: a run written down (world, robots, commands, faults, judge)
``faults``          fault injection, now or at a sim time
``judges``          verdicts from ground truth the robots never see
``run_dir``         a run's directory: device paths, logs, control socket, liveness
``control_socket``  questions and orders to a live run (``hil fault``, ``hil view --attach``)
``record``          the SQLite run record (poses, datagrams, events, verdict)
``in_process``      a whole team in one process over ``mem://``, for deterministic tests

Imports run one way: ``testbed`` uses the others; ``faults`` acts on a ``FaultTarget``
(the parts of a testbed it needs) and ``judges`` on a task's parameters, so neither
imports ``testbed`` or ``scenario``.
"""
