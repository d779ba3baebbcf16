"""Mutation testing of ``reference/`` with cosmic-ray: ``make mutate`` (``python -m tools.mutate``).

- :mod:`tools.mutate.targets`: which theorems and test files judge each module;
- :mod:`tools.mutate.run_theorems`: the per-mutant test command of the theorem suite;
- ``__main__``: the driver (sessions per module and suite, sampling, the report);
- ``cosmic-ray.toml``: the base configuration (which operators are left out, and why);
- ``equivalent/<module>.toml``: the equivalent mutants, each with its reason.
"""
