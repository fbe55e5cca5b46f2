"""Orchestration above the stages: grids and populations of cases run as batches
(:mod:`pilotsim.orchestration.batch`: expansion, per-case analyses, local/Dask runners, resume,
summaries). The report chains still live in their commands (``commands/report.py``,
``commands/_fullpilot_report.py``); see docs/architecture.md."""
