"""The library alone, with your own control law: bring the arm to its ``ready`` pose from
0.1 rad off it on every joint, in a 0.3 m/s current, with a joint PD plus the holding torque
MuJoCo's ``mj_inverse`` computes for the arm at rest there in the water (gravity, buoyancy at
each centre of buoyancy, the current's drag), then report how far from the goal it ended.

    python examples/own_controller.py [--seconds 3]
"""

import argparse

import mujoco
import numpy as np

import bravo_sim

KP = np.array([200.0, 200.0, 150.0, 50.0, 50.0, 20.0])  # [N m/rad] stiff enough for this arm (an assumption, not tuned)
KD = 2.0 * np.sqrt(KP)  # [N m s/rad] near critical damping for a unit inertia


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated time [s]")
    args = parser.parse_args()

    current = bravo_sim.current_velocity(0.3, (0.0, 1.0, 0.0))  # [m/s] world frame
    model = bravo_sim.load_model(current=current)  # the tank scene, water on
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("ready").id)
    arm = bravo_sim.ArmIndex.of(model)
    q_goal = data.qpos[arm.qpos].copy()
    start = data.qpos.copy()

    # The holding torque at the goal: mj_inverse with zero velocity and acceleration, on a
    # data of its own so that it never disturbs the simulation.
    probe = mujoco.MjData(model)
    probe.qpos[:] = data.qpos
    mujoco.mj_inverse(model, probe)
    hold = probe.qfrc_inverse[arm.dof].copy()
    data.qpos[arm.qpos] = start[arm.qpos] + 0.1  # [rad] the start, off the goal

    limits = model.actuator_ctrlrange[arm.actuators, 1]
    for _ in range(int(round(args.seconds / model.opt.timestep))):
        error = q_goal - data.qpos[arm.qpos]
        tau = hold + KP * error - KD * data.qvel[arm.dof]
        data.ctrl[arm.actuators] = np.clip(tau, -limits, limits)
        mujoco.mj_step(model, data)

    drift = np.abs(q_goal - data.qpos[arm.qpos]).max()
    position = bravo_sim.tcp_pose(model, data).position
    print(f"after {data.time:.2f} s: largest joint error {1e3 * drift:.3f} mrad (from 100 mrad), tcp at {np.round(position, 4)} m, "
          f"holding torque {np.round(hold, 2)} N m")
    return 0 if drift < 1e-2 else 1


if __name__ == "__main__":
    raise SystemExit(main())
