"""
A policy on a simulated Franka Panda, pushed off course
=======================================================

:func:`~plyds_sklearn.sim.run_policy` drives a headless PyBullet Panda with a
fitted policy, closed loop: at every step the measured gripper position goes
into ``predict`` and the velocity that comes out is turned into joint
velocities. Half-way through, a push shoves the arm 10 cm upwards; the
certified field brings it back. Without pybullet the example says so and
stops.
"""

import matplotlib.pyplot as plt

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.plotting import plot_arm_paths

try:
    from plyds_sklearn.sim import PandaArm, Push, TaskSpaceMap, run_policy

    arm = PandaArm()
except ImportError as exc:
    print(exc)
    arm = None

if arm is not None:
    motion = load_lasa("Worm")
    policy = PolynomialDSRegressor().fit(motion.data, motion.target)
    plane = TaskSpaceMap.lasa()  # the vertical plane x = 0.5 m, 4 mm per mm
    start = motion.demos[0].pos[0]
    n_steps = round(8.0 / arm.dt)  # 8 s of the arm's control steps
    calm = run_policy(policy, start, arm=arm, task_map=plane, n_steps=n_steps)
    pushed = run_policy(policy, start, arm=arm, task_map=plane, n_steps=n_steps,
                        pushes=[Push(time=1.0, displacement=(0.0, 0.0, 0.1))])
    print(f"final error {1e3 * calm.final_error:.2f} mm; after the push "
          f"{1e3 * pushed.final_error:.2f} mm, recovered {pushed.recovery_time:.2f} s "
          "after it")

    fig = plt.figure(figsize=(11, 4.5))
    plot_arm_paths([calm, pushed], [d.pos for d in motion.demos], ax=fig.add_subplot(1, 2, 1),
                   title="Worm on the Panda (policy coordinates, mm)")
    image = fig.add_subplot(1, 2, 2)
    arm.reset_joints(pushed.joint_positions[len(pushed.time) // 8])
    image.imshow(arm.render(width=400, height=300, target=plane.origin))
    image.set_axis_off()
    image.set_title("the arm during the push (pybullet's renderer)")
    fig.tight_layout()
    plt.show()
    arm.close()
