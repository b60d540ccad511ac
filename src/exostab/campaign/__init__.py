"""Robustness campaigns: seeded Monte Carlo walks over disturbances and reality-gap parameters.

Data flow: a TOML spec (:mod:`~exostab.campaign.spec`) → per-index plans
(:mod:`~exostab.campaign.sampling`) → rollouts (:mod:`~exostab.campaign.rollout`) on a local
process pool or a Ray cluster (:mod:`~exostab.campaign.runner`) → Parquet part files in a
resumable results directory (:mod:`~exostab.campaign.store`) → summary table and plots
(:mod:`~exostab.campaign.report`). See ``docs/campaigns.md``.
"""
