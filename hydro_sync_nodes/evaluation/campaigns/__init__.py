"""Campaigns of many runs: the comparison config, planned runs in batches (runs) on an executor, the comparison
(compare), equal-budget tuning, Monte Carlo and factorial studies (study) and the topology study."""
