"""A run and its lifecycle.

``config``          ``RunConfig``: what a run is asked to be, made once at the edge
``options``         the values a run is configured by, parsed once (argument types, file values)
``testbed``         ``Testbed``: the wiring of a run's parts into its loop
``loop``            the loop as services: the ``Service`` protocol, the checked order, pacing
``services``        the loop's services, one per per-step concern (physics, bases, radio, ...)
``stage``           a scenario's world as it starts: placement, intruder, judge
``placement``       where robots, balls and the intruder start, drawn from a seed
``rig``             the devices robots open by URL: bases, cameras, radio relay, clock
``cameras``         frames exposed at a camera step, delivered one period later
``render_workers``  processes that draw the frames, each with a replica of the world
``serial_sync``     lockstep on the serial lines
``processes``       the team's processes: robots and console, started, watched, restarted
``team_programs``   each robot's and the console's command line
``robot_events``    what the robots did, read from their logs' structured events
``broadcasts``      what the robots broadcast, decoded as a teammate would (for judges)
``robot_config``    what a robot is calibrated for on this floor (``RUN/robot.toml``)
``summary``         ``RunSummary``: what happened, typed and versioned, with its JSON schema
``notes``           what the testbed tells people as the run goes
``supervisor``      the run's child processes: start, watch, stop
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
