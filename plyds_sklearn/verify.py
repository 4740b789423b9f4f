"""Prove an exported policy stable again, with no solver: ``python -m plyds_sklearn.verify``.

Usage::

    python -m plyds_sklearn.verify model.json [more.json ...]

Each file is a :meth:`PolynomialDSRegressor.to_dict
<plyds_sklearn.PolynomialDSRegressor.to_dict>` export (JSON keeps every float
exactly: Python writes the shortest decimal that reads back to the same
double). The proof is redone from the file's numbers alone, in exact rational
arithmetic (:func:`plyds_sklearn.verify_certificate`): no conic solver is
imported or called. The command prints the proof's figures and exits with
status 0 when every file is proved, 1 when a proof fails, 2 when a file
cannot be read as a model.
"""

import argparse
import json
import sys

import numpy as np

__all__ = ["main", "proof_summary"]


def proof_summary(data):
    """Prove an exported model and describe the proof.

    Parameters
    ----------
    data : dict
        A :meth:`~plyds_sklearn.PolynomialDSRegressor.to_dict` export.

    Returns
    -------
    verified : bool
    lines : list of str
        The kind of proof, the proved decay rate and the time bound it
        gives, and (in floating point, for information) ``V``'s and the
        decrease Gram matrix's smallest eigenvalues and the decrease rate.
    """
    from ._polynomial_ds import PolynomialDSRegressor

    model = PolynomialDSRegressor._read_export(data)  # proved anew, exactly
    cert = model.certificate_
    degree = int(np.asarray(model.field_exponents_).sum(axis=1).max())
    lines = [
        f"field: {model.n_features_in_}-D polynomial of degree {degree}, "
        f"Lyapunov function of degree {2 * model.beta_}, attractor "
        f"{np.array2string(np.asarray(model.attractor_), precision=6)}",
        f"proof: {cert.proof} ({'verified' if cert.verified else 'NOT verified'})",
        f"  {cert.message}",
    ]
    if cert.verified:
        lines += [
            f"  proved: dV/dt <= -{cert.decay_rate:.6g} V everywhere, so V falls to 1% of "
            f"its start value within {cert.time_to(0.01):.6g} time units from any start",
            f"  figures (floating point, for information): V(z) >= "
            f"{cert.lyapunov_min_eigenvalue:.6g} |z|^2, -dV/dt >= "
            f"{cert.decrease_rate:.6g} |z|^2, smallest eigenvalue of the repaired G "
            f"{cert.gram_min_eigenvalue:.6g}",
        ]
    return cert.verified, lines


def main(argv=None):
    """Entry point; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m plyds_sklearn.verify",
        description="Re-prove the stability of exported plyds-sklearn policies in exact "
                    "arithmetic (no solver).",
    )
    parser.add_argument("files", nargs="+", help="JSON files written from to_dict()")
    args = parser.parse_args(argv)
    status = 0
    for path in args.files:
        try:
            with open(path, encoding="utf-8") as handle:
                data = json.load(handle)
            verified, lines = proof_summary(data)
        except (OSError, ValueError, KeyError, TypeError, OverflowError) as error:
            print(f"{path}: cannot read a model: {error}", file=sys.stderr)
            status = max(status, 2)
            continue
        print(f"{path}:")
        for line in lines:
            print(f"  {line}")
        if not verified:
            status = max(status, 1)
    return status


if __name__ == "__main__":
    sys.exit(main())
