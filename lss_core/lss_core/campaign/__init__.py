"""Campaigns: many runs of one base plan, each a grid point or a draw of the dispersions.

ROS-free and executor-free (the Dask engine is lss_cli.campaign_engine):

- :mod:`~lss_core.campaign.spec`: the campaign file (root key ``campaign``), validated like a plan;
- :mod:`~lss_core.campaign.paths`: paths into a plan's YAML (``controller.gains.last.kp``);
- :mod:`~lss_core.campaign.cases`: the cases, their resolved plans and hashes (the case ids);
- :mod:`~lss_core.campaign.types`: derived substructure types of dispersed instances;
- :mod:`~lss_core.campaign.readback`: the values a case really runs with, checked against the requested;
- :mod:`~lss_core.campaign.metrics`: the result row's metrics;
- :mod:`~lss_core.campaign.runner`: one case, as a worker runs it;
- :mod:`~lss_core.campaign.store`, :mod:`~lss_core.campaign.prepare`: the campaign directory.

docs/campaigns.md describes the format and the commands.
"""
