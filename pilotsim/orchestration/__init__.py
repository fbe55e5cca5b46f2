"""Orchestration above the stages: grids and populations of cases run as batches
(:mod:`pilotsim.orchestration.batch`: expansion, per-case analyses, local/Dask runners, resume,
summaries), the report chains (:mod:`pilotsim.orchestration.report` for an arm case,
:mod:`pilotsim.orchestration.fullpilot_report` for a composed pilot), the stage chains the
commands share with them (:mod:`pilotsim.orchestration.chains`) and the comparison with published
pilot models (:mod:`pilotsim.orchestration.compare`); see docs/architecture.md."""
