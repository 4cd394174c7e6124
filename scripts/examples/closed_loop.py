#!/usr/bin/env python3
"""The two FMUs in closed loop with fmpy: QuadController.fmu flies Quadcopter.fmu through the
paper's scenario 2 (the 1-cos gust from the north-east) with the offset-free MPC `mpc_dob`.

The FMUs connect by name: the plant's outputs x .. r are the controller's inputs, the
controller's outputs T, tau_phi, tau_theta, tau_psi are the plant's inputs. At every
t_k = k h (Gauss-Seidel, controller first): read the plant's state, set it on the controller,
step the controller, set its command on the plant, step the plant over [t_k, t_k + h].

    python closed_loop.py --fmu-dir target/fmu --out closed_loop.png

Needs fmpy, numpy and matplotlib only. Prints the IAE (m s) and writes the figure.
"""

import argparse
import shutil
from pathlib import Path

import matplotlib
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def open_fmu(path):
    """The model description, an instantiated FMU2Slave and the variables by name."""
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=md.modelName)
    fmu.instantiate()
    return md, fmu, {v.name: v for v in md.modelVariables}


def set_item(fmu, variables, name, item):
    """Sets an enumeration by its item name ('mpc_dob', 'gust')."""
    v = variables[name]
    value = next(int(i.value) for i in v.declaredType.items if i.name == item)
    fmu.setInteger([v.valueReference], [value])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu-dir", default="target/fmu", help="folder with both FMUs")
    ap.add_argument("--out", default="closed_loop.png", help="the PNG to write")
    args = ap.parse_args()
    fmu_dir = Path(args.fmu_dir)
    ctrl_md, ctrl, cv = open_fmu(str(fmu_dir / "QuadController.fmu"))
    plant_md, plant, pv = open_fmu(str(fmu_dir / "Quadcopter.fmu"))

    # Couple by name: every output of one FMU that is an input of the other.
    def links(src, dst):
        return [n for n, v in src.items() if v.causality == "output"
                and n in dst and dst[n].causality == "input"]
    meas, cmd = links(pv, cv), links(cv, pv)
    vrs = lambda variables, names: [variables[n].valueReference for n in names]  # noqa: E731

    stop = float(ctrl_md.defaultExperiment.stopTime)  # 10 s
    h = float(ctrl_md.defaultExperiment.stepSize)     # 0.01 s, the controller's sample period
    for fmu in (ctrl, plant):
        fmu.setupExperiment(startTime=0.0, stopTime=stop)

    ctrl.enterInitializationMode()
    set_item(ctrl, cv, "controller", "mpc_dob")
    set_item(ctrl, cv, "tuning", "default")
    ctrl.exitInitializationMode()
    # The plant starts at rest where the reference starts.
    ref_vrs = vrs(cv, ["x_ref", "y_ref", "z_ref"])
    plant.enterInitializationMode()
    set_item(plant, pv, "wind_model", "gust")
    plant.setReal(vrs(pv, ["x0", "y0", "z0"]), ctrl.getReal(ref_vrs))
    plant.exitInitializationMode()

    meas_out, meas_in = vrs(pv, meas), vrs(cv, meas)
    cmd_out, cmd_in = vrs(cv, cmd), vrs(pv, cmd)
    i_pos = [meas.index(n) for n in ("x", "y", "z")]
    n = int(round(stop / h))
    t = np.arange(n) * h
    pos, ref = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        y = plant.getReal(meas_out)        # the state at t_k
        ctrl.setReal(meas_in, y)
        ctrl.doStep(t[k], h)               # u_k from the measurement at t_k
        plant.setReal(cmd_in, ctrl.getReal(cmd_out))
        plant.doStep(t[k], h)              # u_k held over [t_k, t_k + h]
        pos[k] = [y[i] for i in i_pos]
        ref[k] = ctrl.getReal(ref_vrs)     # the reference at t_k
    for fmu in (ctrl, plant):
        fmu.terminate()
        fmu.freeInstance()
        shutil.rmtree(fmu.unzipDirectory, ignore_errors=True)

    err = np.linalg.norm(ref - pos, axis=1)
    iae = h * float(np.sum(err))           # the left Riemann sum of |xi_ref - xi| dt
    print(f"IAE = {iae:.15g} m s, max error {1000 * err.max():.1f} mm")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    a1.plot(ref[:, 1], ref[:, 0], "k--", label="reference")
    a1.plot(pos[:, 1], pos[:, 0], label="mpc_dob")
    a1.set(xlabel="east y (m)", ylabel="north x (m)", title="Path, scenario 2 (gust)")
    a1.axis("equal")
    a1.legend()
    a2.plot(t, 1000 * err)
    a2.set(xlabel="t (s)", ylabel="|xi_ref - xi| (mm)", title=f"Position error, IAE {iae:.4f} m s")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)


if __name__ == "__main__":
    main()
