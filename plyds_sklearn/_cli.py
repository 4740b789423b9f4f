"""The ``plyds`` command: fit a certified policy on a LASA motion, plot it, run it on an arm."""

import argparse
import sys
from time import perf_counter

import numpy as np

__all__ = ["main"]

DEMO_MOTION = "Sine"
_METHODS = ("bc", "lpvds", "plyds", "seds")


def _degree(text):
    # a positive half-degree, or "auto"
    if text == "auto":
        return text
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"a half-degree is a positive integer; got {text}")
    return value


def _build_parser():
    parser = argparse.ArgumentParser(
        prog="plyds",
        description="Learn globally stable motion policies from demonstrations.",
    )
    commands = parser.add_subparsers(dest="command", required=True)

    def add_fit_options(sub, *, motion_default):
        sub.add_argument("--motion", default=motion_default,
                         help=f"LASA motion name (default: {motion_default})")
        sub.add_argument("--alpha", type=_degree, default="auto",
                         help="half-degree of the field (default: auto, 5 in 2-D)")
        sub.add_argument("--beta", type=_degree, default="auto",
                         help="half-degree of the Lyapunov function (default: auto, "
                              "2 in 2-D)")
        sub.add_argument("--lyapunov", choices=["learned", "quadratic"],
                         default="learned")
        sub.add_argument("--n-train", type=int, default=4,
                         help="demonstrations used for training, the rest are "
                              "held out (default: 4 of 7)")
        sub.add_argument("--out", default="plyds_demo.png",
                         help="PNG file of the plot (default: plyds_demo.png)")
        sub.add_argument("--no-plot", action="store_true", help="skip the PNG")

    demo = commands.add_parser(
        "demo", help=f"fit the embedded default ({DEMO_MOTION}, default estimator)"
    )
    add_fit_options(demo, motion_default=DEMO_MOTION)
    demo.add_argument("--quick", action="store_true",
                      help="alpha=2 and a coarser plot, for smoke tests")
    fit = commands.add_parser("fit", help="fit any LASA motion")
    add_fit_options(fit, motion_default=DEMO_MOTION)
    fit.set_defaults(quick=False)

    simulate = commands.add_parser(
        "simulate", help="run a fitted policy on a simulated Franka Panda (pybullet)"
    )
    simulate.add_argument(
        "--motion", "--task", dest="motion", default=DEMO_MOTION,
        help="a LASA motion (drawn on a vertical plane, 4 mm per mm), a 3-D "
             "manipulation task: prolonged_sine, root_parabola, pick_and_place, or a "
             "full-pose task (position and orientation): pouring, regrasp "
             f"(default: {DEMO_MOTION})")
    simulate.add_argument("--method", choices=sorted(_METHODS), default="plyds",
                          help="estimator to fit (default: plyds); for a full-pose task, "
                               "the position part of a PoseDSRegressor (its own default "
                               "unless --method, --alpha or --beta is given)")
    simulate.add_argument("--alpha", type=_degree, default="auto",
                          help="PLYDS half-degree of the field (default: auto)")
    simulate.add_argument("--beta", type=_degree, default="auto",
                          help="PLYDS half-degree of the Lyapunov function "
                               "(default: auto)")
    simulate.add_argument("--n-demos", type=int, default=10,
                          help="demonstrations generated for a manipulation or "
                               "full-pose task (default: 10)")
    simulate.add_argument("--n-train", type=int, default=None,
                          help="demonstrations used for training, the rest are held "
                               "out and run on the arm (default: about 60%%)")
    simulate.add_argument("--model", default=None,
                          help="load a fitted estimator from this pickle instead of "
                               "fitting one")
    simulate.add_argument("--save-model", default=None,
                          help="pickle the fitted estimator to this file")
    simulate.add_argument("--n-steps", type=int, default=None,
                          help="control steps per rollout, of the arm's 1/240 s "
                               "(default: 2880, 12 s; 4800, 20 s, for 3-D tasks)")
    simulate.add_argument("--push", action="store_true",
                          help="push the end effector 8 cm sideways after 1.5 s")
    simulate.add_argument("--obstacle", type=float, nargs="+", default=None,
                          metavar="C",
                          help="a ball to avoid: its centre's policy coordinates (mm from "
                               "the target, one per dimension) then its radius, e.g. "
                               "--obstacle -20 5 4; the policy runs behind a SafetyFilter")
    simulate.add_argument("--obstacle-margin", type=float, default=0.0,
                          help="clearance kept around the obstacle (mm, default: 0)")
    simulate.add_argument("--frames", default=None,
                          help="folder for camera frames rendered by pybullet "
                               "(of the first rollout)")
    simulate.add_argument("--seed", type=int, default=0,
                          help="seed of the generated demonstrations (default: 0)")
    simulate.add_argument("--out", default="plyds_simulate.png",
                          help="PNG of the end-effector paths (default: "
                               "plyds_simulate.png)")
    simulate.add_argument("--no-plot", action="store_true", help="skip the PNG")

    verify = commands.add_parser(
        "verify", help="re-prove exported policies (JSON from to_dict) in exact "
                       "arithmetic, with no solver; as python -m plyds_sklearn.verify")
    verify.add_argument("files", nargs="+", help="JSON files written from to_dict()")
    return parser


def _run_fit(args, out=None):
    out = sys.stdout if out is None else out
    from .datasets import lasa_motion_names, load_lasa
    from .exceptions import CertificateError
    from .metrics import paper_mse, reproduction_errors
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
    held_out = motion.demos[args.n_train:n_demos]
    rollouts = reproduction_errors(model, [d.pos for d in held_out],
                                   dt=[d.dt for d in held_out])
    print(f"PolynomialDSRegressor(alpha={model.alpha_}, beta={model.beta_}, "
          f"lyapunov={args.lyapunov!r}), smoothing {model.smoothing_:.2g}", file=out)
    print(f"fit time           {fit_time:.3f} s", file=out)
    print(f"train velocity MSE {train_mse:.3f} (mm/s)^2  [1/(2N) sum |error|^2]",
          file=out)
    print(f"test velocity MSE  {test_mse:.3f} (mm/s)^2", file=out)
    print(f"test rollouts      from the {len(held_out)} held-out starts: relative DTW "
          f"{np.mean(rollouts['relative_dtw']):.4f}, rollout MSE "
          f"{np.mean(rollouts['mse']):.2f} mm^2, final distance to the target "
          f"{np.max(rollouts['final_error']):.3f} mm (max)", file=out)
    print(f"certificate        {'VERIFIED' if cert.verified else 'NOT VERIFIED'}: "
          f"{cert.message}", file=out)
    print(f"Lyapunov function  {model.lyapunov_.path}", file=out)
    if not args.no_plot:
        from .plotting import plot_field

        ax = plot_field(
            model, [d.pos for d in motion.demos],
            grid_size=50 if args.quick else 80,
            title=f"{args.motion}: certified PLYDS field (alpha={model.alpha_}, "
                  f"beta={model.beta_})",
        )
        _save_plot(ax, args.out, out)
    return 0


def _save_plot(ax, path, out):
    ax.figure.tight_layout()
    ax.figure.savefig(path, dpi=120)
    print(f"plot               {path}", file=out)


def _make_estimator(args):
    from . import BCRegressor, LPVDSRegressor, PolynomialDSRegressor, SEDSRegressor

    if args.method == "plyds":
        return PolynomialDSRegressor(alpha=args.alpha, beta=args.beta)
    return {"seds": SEDSRegressor, "lpvds": LPVDSRegressor, "bc": BCRegressor}[
        args.method
    ](random_state=0)


def _load_motion(args):
    # (data, map to the arm, default n_steps of a rollout) or an error message
    from .datasets import (lasa_motion_names, load_lasa, make_manipulation_demos,
                           make_pose_demos, manipulation_task_names, pose_task_names)
    from .sim import TaskSpaceMap

    generated = {**dict.fromkeys(manipulation_task_names(), make_manipulation_demos),
                 **dict.fromkeys(pose_task_names(), make_pose_demos)}
    if args.motion in generated:
        if args.n_demos < 2:
            return None, f"--n-demos must be at least 2; got {args.n_demos}"
        data = generated[args.motion](args.motion, n_demos=args.n_demos,
                                      random_state=args.seed)
        return (data, data.workspace_map, 4800), None  # 20 s at 240 Hz
    if args.motion in lasa_motion_names():
        return (load_lasa(args.motion), TaskSpaceMap.lasa(), 2880), None  # 12 s
    names = lasa_motion_names() + manipulation_task_names() + pose_task_names()
    return None, f"unknown motion {args.motion!r}; valid names are: {', '.join(names)}"


def _is_pose(data):
    # a full-pose data set: positions and quaternions, twists
    return data.data.shape[1] == 7


def _make_pose_estimator(args):
    from .orientation import PoseDSRegressor

    default = args.method == "plyds" and args.alpha == "auto" and args.beta == "auto"
    return PoseDSRegressor(position=None if default else _make_estimator(args))


def _start(data, i):
    # the start of held-out demonstration i: a position, or a pose [p, q]
    demo = data.demos[i]
    return np.concatenate([demo.pos[0], demo.quat[0]]) if _is_pose(data) else demo.pos[0]


def _print_test_mse(data, train, model, out):
    from .metrics import paper_mse

    truth, predicted = data.target[~train], model.predict(data.data[~train])
    if not _is_pose(data):
        print(f"test velocity MSE  {paper_mse(truth, predicted):.3f} (mm/s)^2", file=out)
        return
    print(f"test velocity MSE  {paper_mse(truth[:, :3], predicted[:, :3]):.3f} (mm/s)^2 "
          f"linear, {paper_mse(truth[:, 3:], predicted[:, 3:]):.5f} (rad/s)^2 angular",
          file=out)


def _run_simulate(args, out=None):
    import pickle

    from .datasets import pose_task_names
    from .exceptions import CertificateError
    from .sim import PandaArm, Push, run_policy

    out = sys.stdout if out is None else out
    if args.obstacle is not None and args.motion in pose_task_names():
        print(f"plyds: --obstacle is not supported for the full-pose task {args.motion}",
              file=sys.stderr)
        return 2
    loaded, error = _load_motion(args)
    if error:
        print(f"plyds: {error}", file=sys.stderr)
        return 2
    data, task_map, n_steps = loaded
    if args.n_steps is not None and args.n_steps < 1:
        print(f"plyds: --n-steps must be at least 1; got {args.n_steps}",
              file=sys.stderr)
        return 2
    n_steps = args.n_steps or n_steps
    n_demos = len(data.demos)
    n_train = args.n_train or max(1, round(0.6 * n_demos))
    if not 1 <= n_train < n_demos:
        print(f"plyds: --n-train must be in 1..{n_demos - 1}; got {n_train}",
              file=sys.stderr)
        return 2
    train = data.groups < n_train
    pose = _is_pose(data)
    obstacle, error = _obstacle(args, data.data.shape[1])
    if error:
        print(f"plyds: {error}", file=sys.stderr)
        return 2
    if args.model:
        with open(args.model, "rb") as file:
            model = pickle.load(file)
        print(f"loaded {type(model).__name__} from {args.model}", file=out)
    else:
        model = _make_pose_estimator(args) if pose else _make_estimator(args)
        fit_options = {"groups": data.groups[train]} if pose else {}
        start = perf_counter()
        try:
            model.fit(data.data[train], data.target[train], **fit_options)
        except CertificateError as exc:
            print(f"plyds: {exc}", file=sys.stderr)
            return 1
        print(f"fitted {type(model).__name__} on {n_train} of {n_demos} demonstrations "
              f"of {args.motion} in {perf_counter() - start:.2f} s", file=out)
    if args.save_model:
        with open(args.save_model, "wb") as file:
            pickle.dump(model, file)
    _print_test_mse(data, train, model, out)

    policy = model
    if obstacle is not None:
        from .safety import SafetyFilter

        try:
            policy = SafetyFilter(model, [obstacle], margin=args.obstacle_margin)
            policy.predict(data.data[:1])
        except ValueError as exc:
            print(f"plyds: {exc}", file=sys.stderr)
            return 2
        print(f"obstacle           {obstacle!r}, avoided by a SafetyFilter", file=out)

    # 8 cm along the world y axis: sideways for the 3-D tasks, and within the
    # LASA plane (whose first axis is y)
    pushes = [Push(time=1.5, displacement=(0.0, 0.08, 0.0))] if args.push else []
    rollouts = []
    # what "reached" means: 1 cm, and for a pose also run_policy's 2 degrees
    tolerance = "1 cm and 2 degrees" if pose else "1 cm"
    with PandaArm() as arm:
        for i in range(n_train, n_demos):
            result = run_policy(policy, _start(data, i), arm=arm, task_map=task_map,
                                n_steps=n_steps, pushes=pushes)
            rollouts.append(result)
            status = "reached" if result.reached else "NOT reached"
            extra = (f", recovered {result.recovery_time:.2f} s after the push"
                     if result.recovered else "")
            if obstacle is not None:
                clearance = obstacle.barrier(result.policy_position).min()
                extra += f", closest to the obstacle's surface {clearance:.2f} mm"
            angle = f", {result.final_angle_error:.2f} degrees" if pose else ""
            print(f"demo {i}: final error {1e3 * result.final_error:.2f} mm{angle} "
                  f"({status} {tolerance} at {result.reach_time:.2f} s{extra})", file=out)
        if args.frames:
            _write_frames(arm, rollouts[0], args.frames, out)
    reached = sum(r.reached for r in rollouts)
    print(f"arm reached the target ({tolerance}) in {reached} of {len(rollouts)} "
          "rollouts", file=out)
    if not args.no_plot:
        from .plotting import plot_arm_paths

        demos = [d.pos for d in data.demos]
        title = f"{args.motion}: {type(model).__name__} on the Panda"
        if pose:
            # the plot draws the target at the origin: positions relative to it
            rollouts, demos = _relative_to_target(rollouts, demos, task_map)
            title += " (positions)"
        ax = plot_arm_paths(rollouts, demos, title=title)
        _save_plot(ax, args.out, out)
    return 0 if reached == len(rollouts) else 1


def _relative_to_target(rollouts, demos, task_map):
    # pose rollouts and demonstrations (mm in the base frame) moved so that the
    # target is the origin
    from dataclasses import replace

    target = task_map.to_policy(rollouts[0].target)[0]
    return ([replace(r, policy_position=r.policy_position - target) for r in rollouts],
            [d - target for d in demos])


def _obstacle(args, n_dims):
    # (Sphere or None, error message or None) from --obstacle
    if args.obstacle is None:
        return None, None
    from .safety import Sphere

    if len(args.obstacle) != n_dims + 1:
        return None, (f"--obstacle takes {n_dims} centre coordinates and a radius; got "
                      f"{len(args.obstacle)} numbers")
    if not args.obstacle_margin >= 0:
        return None, f"--obstacle-margin must be >= 0; got {args.obstacle_margin}"
    try:
        return Sphere(args.obstacle[:-1], args.obstacle[-1]), None
    except ValueError as exc:
        return None, str(exc)


def _write_frames(arm, result, folder, out, n_frames=12):
    # camera frames of a finished rollout, replayed from its joint positions
    from pathlib import Path

    from .utils._optional import import_optional

    plt = import_optional("matplotlib.pyplot", extra="plot", caller="plyds simulate")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for k, index in enumerate(np.linspace(0, len(result.time) - 1, n_frames).astype(int)):
        arm.reset_joints(result.joint_positions[index])
        plt.imsave(folder / f"frame_{k:02d}.png", arm.render(target=result.target))
    print(f"frames             {folder}/frame_00.png ... frame_{n_frames - 1:02d}.png",
          file=out)


def main(argv=None):
    """Entry point of the ``plyds`` command; returns the exit status."""
    args = _build_parser().parse_args(argv)
    np.set_printoptions(precision=4)
    if args.command == "simulate":
        return _run_simulate(args)
    if args.command == "verify":
        from .verify import main as verify_main  # noqa: PLC0415

        return verify_main(args.files)
    return _run_fit(args)


if __name__ == "__main__":
    sys.exit(main())
