"""``asterisk analyze forces|support|torque|all``: the paper's analysis, paper beside ours."""

from __future__ import annotations

import argparse
from typing import Any

from asterisk_logs.analysis.report import (
    check_distance,
    check_spacing,
    forces_report,
    support_report,
    torque_report,
)
from asterisk_logs.cli.common import (
    add_geometry_option,
    model_from_args,
    print_json,
    table,
    verb_parser,
)

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``analyze`` verb."""
    p = verb_parser(
        sub,
        "analyze",
        "the paper's analysis (III-D): force directions, support ranges, torques; writes nothing",
        "asterisk analyze forces --l 300 --d 100 --json",
    )
    p.add_argument(
        "what",
        choices=("forces", "support", "torque", "all"),
        help="forces: eqs (1)-(4); support: Tables I/II; torque: III-D.2; all: every one",
    )
    p.add_argument(
        "--l",
        type=float,
        nargs="+",
        metavar="MM",
        default=None,
        help="rung spacing(s) l, 100..600 mm (forces, torque: default 300; support: 250 300 340)",
    )
    p.add_argument(
        "--d",
        type=float,
        metavar="MM",
        default=None,
        help="body distance d, 10..300 mm (default: the geometry's, 100)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    add_geometry_option(p)
    p.set_defaults(func=run)


def _print_forces(rep: dict[str, Any]) -> None:
    print(
        f"Equations (1)-(4): l = {rep['l_mm']:g} mm, d = {rep['d_mm']:g} mm, "
        f"M = {rep['mass_kg']} kg"
    )
    print(
        table(
            ["alpha", "f_x1 N", "f_z1 N", "F1 deg", "f_x2 N", "f_z2 N", "F2 deg"],
            [
                [
                    r["alpha"],
                    r["f_x1_N"],
                    r["f_z1_N"],
                    r["F1_deg"],
                    r["f_x2_N"],
                    r["f_z2_N"],
                    r["F2_deg"],
                ]
                for r in rep["rows"]
            ],
        )
    )
    paper = rep.get("paper", {})
    print(
        table(
            ["", "ours from", "ours to", "paper from", "paper to"],
            [
                [name, *rep[name], *(paper.get(name) or [None, None])]
                for name in ("F1_deg", "F2_deg")
            ],
        )
    )


def _print_support(rep: dict[str, Any]) -> None:
    for key, title in (("table_I", "Table I"), ("table_II", "Table II")):
        t = rep[key]
        print(
            f"{title} (hooking from {t['hooking']}): "
            "angle range the three feet always support [deg]"
        )
        rows = []
        for r in t["rows"]:
            pu = r["paper_upper_deg"] or [None, None]
            pl = r["paper_lower_deg"] or [None, None]
            rows.append([r["l_mm"], *r["upper_deg"], *pu, *r["lower_deg"], *pl])
        print(table(["l mm", "upper", "~", "paper", "~", "lower", "~", "paper", "~"], rows))


def _print_torque(rep: dict[str, Any]) -> None:
    print(
        f"Maximum torque during the lift [kgf*cm] at l = {rep['l_mm']:g} mm, d = "
        f"{rep['d_mm']:g} mm (legs 1, 5 share F1; leg 3 carries F2)"
    )
    names = list(rep["paper_kgfcm"])
    print(
        table(
            ["alpha", *names],
            [[r["alpha"], *(r[f"{n}_kgfcm"] for n in names)] for r in rep["rows"]],
        )
    )
    paper = rep["paper_kgfcm"]
    first, last = rep["rows"][0], rep["rows"][-1]
    print(
        table(
            ["joint", "ours a=0.9", "paper a=0.9", "ours a=0.1", "paper a=0.1"],
            [
                [
                    n,
                    first[f"{n}_kgfcm"],
                    paper[n]["alpha_0.9"],
                    last[f"{n}_kgfcm"],
                    paper[n]["alpha_0.1"],
                ]
                for n in names
            ],
        )
    )
    lim = rep["limit_kgfcm"]
    verdict = "within" if rep["within_limit"] else "ABOVE"
    print(
        f"peak {rep['peak_kgfcm']:.1f} kgf*cm: {verdict} the DX-117 limit "
        f"({lim['datasheet']:.1f} kgf*cm datasheet, {lim['paper']:g} in the paper)"
    )


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk analyze``."""
    model = model_from_args(args)
    for l_mm in args.l or ():
        check_spacing(l_mm)
    if args.d is not None:
        check_distance(args.d)
        model = model.with_ladder(body_distance_m=args.d / 1e3)
    d_mm = model.ladder.body_distance_m * 1e3
    out: dict[str, Any] = {}
    if args.what in ("forces", "all"):
        spacings = args.l or [300.0]
        reps = [forces_report(model, l_mm, d_mm) for l_mm in spacings]
        out["forces"] = reps[0] if len(reps) == 1 else {"by_l": reps}
        if not args.json:
            for rep in reps:
                _print_forces(rep)
    if args.what in ("support", "all"):
        out["support"] = support_report(model, args.l or (250.0, 300.0, 340.0))
        if not args.json:
            _print_support(out["support"])
    if args.what in ("torque", "all"):
        spacings = args.l or [model.ladder.rung_spacing_m * 1e3]
        torques = []
        for l_mm in spacings:
            rep = torque_report(model.with_ladder(rung_spacing_m=l_mm / 1e3))
            torques.append({"l_mm": l_mm, "d_mm": d_mm, **rep})
            if not args.json:
                _print_torque(torques[-1])
        out["torque"] = torques[0] if len(torques) == 1 else {"by_l": torques}
    if args.json:
        print_json(out[args.what] if args.what != "all" else out)
    return 0
