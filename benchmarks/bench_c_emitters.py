"""The C export's emitter against sympy's C code printer, on the same fields.

For each field (LASA Angle at the defaults, a 3-D and a 7-D system at
``alpha=2``) it builds two headers with the same interface: the package's
(:func:`plyds_sklearn.export.to_c`: a recurrence for the monomials, then a
table of coefficients and a dot product per axis) and one whose velocity is
``sympy.ccode`` of each component in Horner form (``sympy.horner``), with
``u = (x - attractor) / axis_scale`` as in the package's. Both are built
with ``cc -std=c99 -O2`` and timed on 100 000 states in one call; it prints
nanoseconds per state, the largest difference from ``predict`` (relative to
the largest velocity) and the lines of C::

    python benchmarks/bench_c_emitters.py [--repeats 5]

It needs sympy (not a dependency of the package) and a C compiler.
"""

import argparse
import tempfile
import warnings
from time import perf_counter

import numpy as np

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.export import to_c
from plyds_sklearn.export._build import compiled_header, find_compiler

from ._provenance import header, provenance
from .bench_speed import stable_system


def sympy_header(model, prefix):
    """A header with ``to_c``'s interface whose velocity is sympy's Horner form."""
    import sympy

    n_dims = model.n_features_in_
    u = sympy.symbols(f"u0:{n_dims}")
    lines = [f"#ifndef {prefix.upper()}_H_", f"#define {prefix.upper()}_H_",
             "#include <math.h>",
             f"static inline void {prefix}_velocity(const double *x, double *xdot)", "{"]
    for j in range(n_dims):
        lines.append(f"    const double u{j} = (x[{j}] - {float(model.attractor_[j])!r}) / "
                     f"{float(model.axis_scale_[j])!r};")
    for i in range(n_dims):
        terms = [sympy.Float(repr(float(c)), 17) * sympy.Mul(*[u[j] ** int(p)
                                                              for j, p in enumerate(e)])
                 for c, e in zip(model.coef_[:, i], model.field_exponents_)]
        expression = sympy.horner(sympy.Add(*terms), wrt=u[0])
        lines.append(f"    xdot[{i}] = {float(model.axis_scale_[i])!r} * ({sympy.ccode(expression)});")
    lines += ["}", f"static inline double {prefix}_lyapunov(const double *x)",
              "{ (void)x; return 0.0; }", "#endif"]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    print(header(provenance("python -m benchmarks.bench_c_emitters", argv)), end="")
    if find_compiler() is None:
        print("no C compiler (cc): nothing to measure")
        return 1
    angle = load_lasa("Angle")
    X3, y3 = stable_system(3)
    X7, y7 = stable_system(7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fields = [("2-D default (Angle)", PolynomialDSRegressor().fit(angle.data, angle.target),
                   angle.data),
                  ("3-D, alpha=2", PolynomialDSRegressor(alpha=2, beta=1).fit(X3, y3), X3),
                  ("7-D, alpha=2", PolynomialDSRegressor(alpha=2, beta=1).fit(X7, y7), X7)]
    print(f"ns per state over 100 000 states (median of {args.repeats}); error: largest "
          "|C - predict| / largest |predict|")
    with tempfile.TemporaryDirectory() as directory:
        for k, (name, model, X) in enumerate(fields):
            rng = np.random.default_rng(k)
            states = X[rng.integers(len(X), size=100_000)] + rng.normal(size=(100_000, X.shape[1]))
            expected = model.predict(states)
            row = [f"{name:<20}"]
            for label, source in [("package", to_c(model, prefix=f"own{k}")),
                                  ("sympy Horner", sympy_header(model, f"sym{k}"))]:
                prefix = f"own{k}" if label == "package" else f"sym{k}"
                velocity, _, _ = compiled_header(source, prefix, model.n_features_in_,
                                                 directory)
                times = []
                for _ in range(args.repeats):
                    start = perf_counter()
                    got = velocity(states)
                    times.append(perf_counter() - start)
                error = np.abs(got - expected).max() / np.abs(expected).max()
                row.append(f"{label} {np.median(times) / len(states) * 1e9:7.1f} ns "
                           f"(error {error:.1e}, {source.count(chr(10))} lines)")
            print("  ".join(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
