"""A fleet's logs through the estimator on a distributed engine (Dask), and pack health.

``logs`` finds the logs, ``flight`` runs one (import, offline, metrics, the learnt pack),
``runner`` runs many on a Dask cluster (local on all cores by default, or a scheduler's
address), resumable, ``tables`` writes the fleet and pack tables (Parquet), ``page`` the fleet
page of the HTML report, ``simulated`` a fleet with known pack ageing to check it against.
"""
