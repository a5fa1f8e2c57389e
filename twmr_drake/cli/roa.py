"""``twmr-drake roa``: certified region of attraction (SOS) of a controller.

Certify an ellipsoid {x^T S x <= rho} of the continuous closed loop of equations (1)-(2) (flat
ground, no resistance) with a sum-of-squares program (Drake MathematicalProgram), exact in sin/cos
by rigorous remainder enclosures; rho by bisection. State order [x, xdot, theta, thetadot]. The
certificate is for the continuous loop, not the 100 Hz sampled one.

For ``ftpc`` and ``smc`` no certificate exists; the command says so and exits 0 (with ``--json``:
``{"controller": ..., "certificate": null, "reason": ...}``).
"""

from __future__ import annotations

import os
import sys

from twmr_drake import files
from twmr_drake.analysis.roa import certificates
from twmr_drake.analysis.roa.soundness import check_certificate, zoh_report
from twmr_drake.cli import args as cli
from twmr_drake.control.registry import ALL_CONTROLLER_NAMES
from twmr_drake.errors import OutputError
from twmr_drake.model.serialize import json_text

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add ``roa`` to the ``twmr-drake`` sub-parsers."""
    p = cli.add_command(subparsers, "roa", run, __doc__)
    p.add_argument(
        "--controller",
        required=True,
        choices=ALL_CONTROLLER_NAMES,
        metavar="NAME",
        help="one of " + ", ".join(ALL_CONTROLLER_NAMES) + " (ftpc and smc have no certificate)",
    )
    cli.add_json(p)
    cli.add_out(p, None, "also write DIR/roa_<NAME>.json")
    p.add_argument(
        "--torque-limit",
        type=cli.float_argument(positive=True),
        default=None,
        metavar="U",
        help="torque limit in N*m: the certified set is restricted to |u| <= U (default: none)",
    )
    p.add_argument(
        "--degree",
        type=int,
        default=None,
        choices=(4, 6, 8),
        help="SOS degree (default 6 for linear laws, 4 for the FLC; 8 is tighter and ~10x slower)",
    )
    solvers = ("csdp", "clarabel", "scs")
    p.add_argument("--solver", default="csdp", choices=solvers, help="SDP solver (default csdp)")
    p.add_argument(
        "--check",
        action="store_true",
        help="run the simulation soundness check (and a 100 Hz ZOH report, for information)",
    )
    p.add_argument(
        "--samples",
        type=cli.int_argument(minimum=2, maximum=cli.MAX_CHECK_SAMPLES),
        default=1200,
        metavar="N",
        help="states for --check (half inside, half in the 0.95-1.0 shell; default 1200)",
    )


def _write(out_dir: str, name: str, payload: dict) -> str:
    try:
        os.makedirs(out_dir, exist_ok=True)
        path = os.path.join(out_dir, f"roa_{name}.json")
        files.write_text(path, json_text(payload, indent=2) + "\n")
    except OSError as err:
        raise OutputError(f"cannot write to {out_dir!r}: {err}") from None
    return path


def run(args) -> int:
    """Run ``roa``; returns the exit status (0; 1 if --check finds a soundness failure)."""
    name = args.controller
    if name in certificates.UNAVAILABLE:
        reason = certificates.UNAVAILABLE[name]
        payload = {"controller": name, "certificate": None, "reason": reason}
        if args.out:
            _write(args.out, name, payload)
        print(json_text(payload, indent=2) if args.json else f"{name}: {reason}")
        return 0
    # a CertificateError (bad degree or solver for this law) reaches main
    cert = certificates.certify(
        name, torque_limit=args.torque_limit, degree=args.degree, solver=args.solver
    )
    payload = cert.to_dict()
    status = 0
    report = None
    if args.check:
        n_in = args.samples // 2
        report = check_certificate(cert, n_interior=n_in, n_boundary=args.samples - n_in)
        payload["soundness"] = report.to_dict()
        payload["zoh_report"] = zoh_report(cert)
        if not report.passed:
            print(report.message, file=sys.stderr)
            status = 1
    if args.out:
        path = _write(args.out, name, payload)
        if not args.json:
            print(f"wrote {path}")
    if args.json:
        print(json_text(payload, indent=2))
    else:
        print(cert.summary())
        if report is not None:
            print(("  soundness: " if report.passed else "  ") + report.message.splitlines()[0])
            z = payload["zoh_report"]
            print(
                f"  100 Hz ZOH (information, not certified): "
                f"{z.get('fraction_stayed_in_set', 0):.1%} of {z.get('n_samples')} states stayed "
                f"in the set, {z.get('fraction_fallen', 0):.1%} fell"
            )
    return status
