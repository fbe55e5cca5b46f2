"""pilotsim compare RESULT (the command; the comparison itself is :mod:`pilotsim.orchestration.compare`):
pilotsim's linear BDFT against published / user pilot models and experimental (frequency, damping) tables.

References, in this order: ``--ref`` names or files (default: the case's ``compare.references``),
the case's ``compare.user_references`` (from the result's provenance ``case_text``, or from
``--case CASE``), and ``--ref-file FILE.yaml`` (one reference mapping, a list of them, or
``{references: [...]}``). Inline references are validated by the registry
(:func:`pilotsim.references.reference_from_dict`): a malformed one is a one-line DataError.
"""
from __future__ import annotations


import click

from pilotsim.commands._common import overwrite_option
from pilotsim.orchestration.compare import default_compare_path, run_compare


@click.command("compare")
@overwrite_option
@click.argument("result")
@click.option("--ref", "refs", multiple=True, default=None,
              help="reference model name or YAML file (repeatable; default: the case's compare.references, "
                   "else mayo-meso and mayo-ecto)")
@click.option("--case", "case", default=None,
              help="case whose compare.user_references (and band, integrator poles, lever length) are used "
                   "(default: the result's provenance case_text)")
@click.option("--ref-file", "ref_files", multiple=True,
              help="YAML file with user references (one mapping or a list; repeatable)")
@click.option("--experimental", default=None,
              help="CSV table with columns position_pct, f_hz, zeta compared with the impedance stage")
@click.option("--impedance-rows", type=click.Choice(["total", "intrinsic"]), default="total", show_default=True,
              help="impedance rows for --experimental: reflex on (total) or Kp = Kd = 0 (intrinsic)")
@click.option("--setting", default=None, type=int, help="bdft_linear setting index (default: all)")
@click.option("--lever-length", default=None, type=float, help="L [m] for Mayo-type references "
              "(default: the case's inceptor length)")
@click.option("--band", default=None, help="metric band FROM:TO [Hz] (default: the case's compare.band_hz)")
@click.option("--plot", "plot_path", default=None, help="Bode figure (PNG + SVG)")
@click.option("--out", default=None, help="comparison file (default: RESULT's name + _compare.h5 next to it; "
              "RESULT itself adds the group 'comparison' to it)")
def command(result, refs, case, ref_files, experimental, impedance_rows, setting, lever_length, band, plot_path,
            out):
    """Overlay and score pilotsim's BDFT against reference pilot models. The input is not modified:
    the comparison (with a copy of the compared groups) goes to its own file."""
    run_compare(result, refs=refs or None, case=case, ref_files=ref_files, setting=setting,
                lever_length=lever_length, band=band, plot_path=plot_path, experimental=experimental,
                impedance_rows=impedance_rows, echo=click.echo, out=out or default_compare_path(result))
