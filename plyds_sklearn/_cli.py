"""The ``plyds`` command: fit a certified policy on a LASA motion and plot it."""

import argparse
import sys
from time import perf_counter

import numpy as np

__all__ = ["main"]

DEMO_MOTION = "Sine"


def _build_parser():
    parser = argparse.ArgumentParser(
        prog="plyds",
        description="Learn globally stable motion policies from demonstrations.",
    )
    commands = parser.add_subparsers(dest="command", required=True)

    def add_fit_options(sub, *, motion_default):
        sub.add_argument("--motion", default=motion_default,
                         help=f"LASA motion name (default: {motion_default})")
        sub.add_argument("--alpha", type=int, default=3,
                         help="half-degree of the field (default: 3, degree 6)")
        sub.add_argument("--beta", type=int, default=1,
                         help="half-degree of the Lyapunov function (default: 1)")
        sub.add_argument("--lyapunov", choices=["learned", "quadratic"],
                         default="learned")
        sub.add_argument("--n-train", type=int, default=4,
                         help="demonstrations used for training, the rest are "
                              "held out (default: 4 of 7)")
        sub.add_argument("--out", default="plyds_demo.png",
                         help="PNG file of the plot (default: plyds_demo.png)")
        sub.add_argument("--no-plot", action="store_true", help="skip the PNG")

    demo = commands.add_parser(
        "demo", help=f"fit the embedded default ({DEMO_MOTION}, alpha=3, beta=1)"
    )
    add_fit_options(demo, motion_default=DEMO_MOTION)
    demo.add_argument("--quick", action="store_true",
                      help="alpha=2 and a coarser plot, for smoke tests")
    fit = commands.add_parser("fit", help="fit any LASA motion")
    add_fit_options(fit, motion_default=DEMO_MOTION)
    fit.set_defaults(quick=False)
    return parser


def _run_fit(args, out=None):
    out = sys.stdout if out is None else out
    from .datasets import lasa_motion_names, load_lasa
    from .exceptions import CertificateError
    from .metrics import paper_mse
    from ._polynomial_ds import PolynomialDSRegressor

    if args.motion not in lasa_motion_names():
        print(f"plyds: unknown motion {args.motion!r}; valid names are: "
              f"{', '.join(lasa_motion_names())}", file=sys.stderr)
        return 2
    motion = load_lasa(args.motion)
    n_demos = len(motion.demos)
    if not 1 <= args.n_train < n_demos:
        print(f"plyds: --n-train must be in 1..{n_demos - 1}; got {args.n_train}",
              file=sys.stderr)
        return 2
    alpha = 2 if args.quick else args.alpha
    train = motion.groups < args.n_train
    model = PolynomialDSRegressor(alpha=alpha, beta=args.beta, lyapunov=args.lyapunov)
    print(f"motion {args.motion}: {n_demos} demonstrations x {len(motion.demos[0].pos)} "
          f"samples; training on {args.n_train}, testing on {n_demos - args.n_train}",
          file=out)
    start = perf_counter()
    try:
        model.fit(motion.data[train], motion.target[train])
    except CertificateError as exc:
        print(f"plyds: {exc}", file=sys.stderr)
        return 1
    fit_time = perf_counter() - start
    train_mse = paper_mse(motion.target[train], model.predict(motion.data[train]))
    test_mse = paper_mse(motion.target[~train], model.predict(motion.data[~train]))
    cert = model.certificate_
    print(f"PolynomialDSRegressor(alpha={alpha}, beta={args.beta}, "
          f"lyapunov={args.lyapunov!r})", file=out)
    print(f"fit time           {fit_time:.3f} s", file=out)
    print(f"train velocity MSE {train_mse:.3f} (mm/s)^2  [1/(2N) sum |error|^2]",
          file=out)
    print(f"test velocity MSE  {test_mse:.3f} (mm/s)^2", file=out)
    print(f"certificate        {'VERIFIED' if cert.verified else 'NOT VERIFIED'}: "
          f"{cert.message}", file=out)
    print(f"Lyapunov function  {model.lyapunov_.path}", file=out)
    if not args.no_plot:
        from .plotting import plot_field

        ax = plot_field(
            model, [d.pos for d in motion.demos],
            grid_size=50 if args.quick else 80,
            title=f"{args.motion}: certified PLYDS field (alpha={alpha}, beta={args.beta})",
        )
        ax.figure.tight_layout()
        ax.figure.savefig(args.out, dpi=120)
        print(f"plot               {args.out}", file=out)
    return 0


def main(argv=None):
    """Entry point of the ``plyds`` command; returns the exit status."""
    args = _build_parser().parse_args(argv)
    np.set_printoptions(precision=4)
    return _run_fit(args)


if __name__ == "__main__":
    sys.exit(main())
