"""Python references of the published ReMAP-DP computations, used as oracles by the tests."""
