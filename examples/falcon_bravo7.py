"""The Falcon + Bravo 7 scenario through the Python API: CWBC and HWBC runs, the contact point's pose error and
the vehicle's roll and pitch, in one figure (docs/falcon_bravo7.png).

    python examples/falcon_bravo7.py [OUT.png] [--duration S]

Roll and pitch are unactuated on this vehicle (its five thrusters span four axes): the restoring moment of
its centre of buoyancy above its centre of mass holds them while the stack changes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin

import uvms_wbc


def pose_errors(robot: uvms_wbc.UVMS, q: np.ndarray, frame: str, target: np.ndarray,
                quaternion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position error [m] and attitude error [deg] of ``frame`` over the configurations ``q`` (K, nq)."""
    w, x, y, z = quaternion / np.linalg.norm(quaternion)
    R_ref = pin.Quaternion(w, x, y, z).toRotationMatrix()
    pos, ang = [], []
    for row in q:
        M = robot.frame_placement(row, frame)
        pos.append(np.linalg.norm(M.translation - target))
        ang.append(np.rad2deg(np.linalg.norm(pin.log3(R_ref @ M.rotation.T))))
    return np.array(pos), np.array(ang)


def rpy_deg(q: np.ndarray) -> np.ndarray:
    return np.rad2deg([pin.rpy.matrixToRpy(pin.Quaternion(r[6], r[3], r[4], r[5]).toRotationMatrix()) for r in q])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="docs/falcon_bravo7.png")
    parser.add_argument("--duration", type=float, default=None)
    args = parser.parse_args()
    scenario = uvms_wbc.load_scenario("falcon-bravo7")
    specs = {spec.name: spec.values for spec in scenario.tasks}
    reach, orient = specs["reach"], specs["orient"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for controller, style in (("cwbc", "-"), ("hwbc", "--")):
        sim = uvms_wbc.Simulation(scenario, controller=controller, duration=args.duration)
        result = sim.run()
        t, q = result.arrays["t"], result.arrays["q"]
        pos, ang = pose_errors(sim.robot, q, reach["frame"], np.asarray(reach["target"]),
                               np.asarray(orient["quaternion"]))
        rpy = rpy_deg(q)
        att = result.metrics["roll_pitch_range_deg"]
        print(f"{controller}: complete {result.complete}; at the end position error {1e3 * pos[-1]:.1f} mm, "
              f"attitude error {ang[-1]:.2f} deg; roll {att['roll'][0]:+.1f} .. {att['roll'][1]:+.1f} deg, "
              f"pitch {att['pitch'][0]:+.1f} .. {att['pitch'][1]:+.1f} deg")
        axes[0].semilogy(t, 1e3 * pos, style, label=controller.upper())
        axes[1].plot(t, ang, style, label=controller.upper())
        axes[2].plot(t, rpy[:, 0], style, color="C0", label=f"roll, {controller.upper()}")
        axes[2].plot(t, rpy[:, 1], style, color="C3", label=f"pitch, {controller.upper()}")
    for event in scenario.stack.events:
        for ax in axes:
            ax.axvline(event.at, color="0.6", lw=0.8)
        axes[0].annotate(event.label, (event.at, 1.0), xycoords=("data", "axes fraction"), rotation=90,
                         va="top", ha="right", fontsize=7, color="0.4")
    axes[0].set_ylabel("contact point\nposition error [mm]")
    axes[1].set_ylabel("contact frame\nattitude error [deg]")
    axes[2].set_ylabel("vehicle attitude [deg]\n(unactuated)")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=2)
    fig.suptitle("Falcon + Bravo 7 (rank-4 thrusters): reach and hold a pose while the stack changes")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
