"""The team's tasks (town crier, find a static object, capture an evading target) and how
the team divides them (``allocation``)."""
