"""pilotsim check CASE...: validate and build, no solve."""
import click
import numpy as np

from pilotsim.commands._common import set_option


@click.command("check")
@click.argument("cases", nargs=-1, required=True)
@set_option
def command(cases, overrides):
    """Validate case files, build their Exudyn models and test that the grip is reachable at every
    lever position the case analyses (position-level inverse kinematics; no dynamics)."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.case.load import load_case
    from pilotsim.errors import CaseError
    from pilotsim.model.assembly import build_from_case

    for name in cases:
        case = load_case(name, overrides)
        model = build_from_case(case)
        s = ExudynSystem(model)
        d = s.dof()
        reach = _reachability(case, model)
        bad = [r for r in reach if r[1] is None]
        if bad:
            pct, _, msg = bad[0]
            at = f" at {pct:g}% of travel" if pct is not None else ""
            raise CaseError(f"{case.path}: inceptor: the grip is not reachable{at} ({len(bad)} of "
                            f"{len(reach)} tested positions; lever {model.inceptor.length:.3f} m from the "
                            f"pivot {case.spec.inceptor.pivot_m} m): {msg}")
        click.echo(f"{case.path}: OK  case '{case.name}', model '{model.name}' ({model.side} side)")
        click.echo(f"  bodies   : {', '.join(s.body_names)}")
        click.echo(f"  joints   : {', '.join(j.name for j in model.joints)}"
                   + (", grip" if model.inceptor is not None and model.grip_body else ""))
        click.echo(f"  DOF      : {d['degreeOfFreedom']} (ODE2 coordinates {d['nODE2']}, algebraic equations "
                   f"{d['nAE']}, of them {d['nPureAE']} free generic-joint axes)")
        click.echo(f"  muscles  : {len(model.muscles)}" +
                   (f" ({', '.join(model.muscle_names[:6])}{', ...' if len(model.muscles) > 6 else ''})"
                    if model.muscles else ""))
        if model.strength is not None:
            click.echo(f"  strength : F0 x {model.strength.describe()}")
        inc = model.inceptor
        if inc is not None:
            ang = ", ".join(f"{n} {np.degrees(a):.2f} deg" for n, a in zip(inc.axis_names, inc.angles0))
            pct = getattr(inc.spec, "position_pct", None)
            click.echo(f"  inceptor : {inc.kind}, L {inc.length:.3f} m, m {inc.mass:.2f} kg, {ang}"
                       + (f" ({pct:g}% of travel)" if pct is not None else "") + f", grip {inc.grip}")
        if reach:
            click.echo("  reach    : grip reachable at "
                       + ", ".join(f"{p:g}%" if p is not None else "the case position" for p, _, _ in reach)
                       + f" (IK residual <= {max(r for _, r, _ in reach):.1e} m)")
        elif model.inceptor is None:
            click.echo("  reach    : no inceptor")
        elif model.grip_body is None and not model.grips:
            click.echo("  reach    : no grip (the model does not hold the inceptor)")
        else:
            click.echo("  reach    : not tested here (the hands of a torso model are placed by the "
                       "full-pilot posture stage)")
        for model_name, where in _checked_model_files(case):
            _muscle_checks(model_name, where)


def _reachability(case, model):
    """IK at the case's lever position and at its impedance positions (seat-fixed limbs only)."""
    from pilotsim.stages.inverse import grip_reachability, seat_fixed_limb

    if not seat_fixed_limb(model):
        return []
    inc = case.spec.inceptor
    if inc.kind == "collective":
        positions = sorted({float(inc.position_pct), *map(float, case.spec.impedance.positions_pct)})
    else:
        positions = [None]
    return grip_reachability(case, positions)


def _checked_model_files(case):
    """(model name, folder) of the files whose muscles `check` validates: the case's model, or for
    a pilot composed at load time its tree (printed) and each distinct limb file."""
    from pilotsim import paths
    from pilotsim.model.compose import composition_tree, is_composition
    from pilotsim.schema import read_raw

    where = case.path.parent if case.path else None
    path = paths.resolve(case.spec.model, "models", relative_to=where)
    raw = read_raw(path) if path is not None else {}
    if not is_composition(raw):
        return [(case.spec.model, where)]
    lines, cf = composition_tree(raw, path)
    for line in lines:
        click.echo(f"  {line}")
    return [(m, path.parent) for m in dict.fromkeys(p.model for p in cf.compose.limbs)]


def _muscle_checks(model_name, where):
    """Warnings for a limb model's muscles: declared function vs moment-arm sign in the model's
    reference posture, specific tension F0/PCSA (pilotsim.stages.validation)."""
    from pilotsim.model.assembly import build_model, load_model_file
    from pilotsim.stages.validation import reference_posture_checks, specific_tension_warnings

    mf, path = load_model_file(model_name, where)
    specs = mf.muscles
    warnings = specific_tension_warnings(specs)
    declared = any(m.function for m in specs)
    if declared and mf.bodies:
        try:
            res = reference_posture_checks(build_model(str(path), side=mf.side), specs)
            warnings += [f"{w} (reference posture)" for w in res["sign"]]
        except Exception as exc:  # noqa: BLE001 - the checks are advisory; the case itself built above
            warnings.append(f"moment-arm sign check not possible for this model ({str(exc).splitlines()[0][:100]})")
    n_fun = sum(bool(m.function) for m in specs)
    n_pcsa = sum(m.pcsa_cm2 is not None for m in specs)
    click.echo(f"  muscle checks: {n_fun} of {len(specs)} muscles declare a function, {n_pcsa} a PCSA; "
               f"{len(warnings)} warning(s)")
    for w in warnings:
        click.echo(f"  WARNING  {path.name}: muscle {w}")
