"""The simulation session: scenarios as typed data, their kinds, and running both sides of one.

:mod:`lab.sim.scenario` (the scenario types and the TOML edge), :mod:`lab.sim.kinds` (one module
per scenario kind, registered by name), :mod:`lab.sim.assembly` (building a scenario's two
sides), :mod:`lab.sim.run` (the run loops of ``ers7 run``, ``sim`` and ``robot``),
:mod:`lab.sim.reports` and :mod:`lab.sim.progress` (what a run says while and after it runs).
"""
