"""Campaigns: many seeded runs, scheduled by Dask, recorded in SQLite, reported for people.

``spec``    the campaign file: a matrix of worlds, tasks, placements, fault plans and seeds,
            and the cells (one run each) it expands to
``cell``    one cell's run, in a child process of its own (the same run ``hil run`` makes),
            killed at its wall limit with everything it started
``db``      the campaign database: one row per cell, written as each finishes
``runner``  the cells still missing, on an embedded ``LocalCluster`` or a given scheduler
``report``  success rates with confidence intervals, time distributions against the seed's
            chapter-8 figures, failures with their rerun commands: HTML and PNG

``hil bench tasks`` and ``hil bench faults`` run their runs through ``cell`` too.
"""
