"""The paper's figures and the method studies (not part of the wheel): the ``eval_*`` scripts,
the report builder (``eval_report``), ``interpolation_study`` and ``grow_explore``.  Speed and
memory are :mod:`benchmarks`.  ``python3 -m evaluation`` lists the scripts; README.md says what
each computes, its command and the doc it feeds."""
