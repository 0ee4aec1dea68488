"""Benchmarks behind ``hil bench``: each module registers one subcommand that prints JSON
(its figures and the conditions they ran under, ``hivemind.benchmarks.conditions``).
The list of them is ``hil.commands.bench.BENCH_MODULES``."""
