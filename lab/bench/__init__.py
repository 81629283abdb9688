"""The benches behind ``ers7 bench``: speed (bus, motion, trial), vision, where acquisition lands, the gait landscape.

One module a bench; each returns a JSON-ready report with the machine it ran on
(:func:`lab.bench.machine.machine`).  Recorded results live in ``benchmarks/RESULTS.md``.
"""
