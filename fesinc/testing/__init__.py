"""Test helpers shipped with the package: generated scenes and the backend conformance suite.

- ``fesinc.testing.scenes``: consistent generated scenes of any size (benchmarks);
- ``fesinc.testing.conformance``: named cases with their exact answers, which every
  registered backend must pass, and the judge that compares by capabilities;
- ``fesinc.testing.strategies_hypothesis``: hypothesis strategies for random small
  models (imports ``hypothesis``, a dev dependency; nothing else here does).
"""
