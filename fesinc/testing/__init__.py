"""Test helpers shipped with the package: generated scenes and the backend conformance suite.

``fesinc.testing.scenes`` builds consistent scenes of any size (benchmarks);
``fesinc.testing.conformance`` holds named cases with their exact answers, which
every registered backend must pass.
"""
