"""The fmpy side of `harness bench`.

Usage:
  bench_fmpy_loop.py CONTROLLER.fmu PLANT.fmu CONTROLLER_INDEX STEPS H
      The coupled controller + plant loop of the study with fmpy's FMU2Slave, timed in the same
      way as the harness's raw loop (same calls, same order). Prints one JSON object:
      {"steps", "total" (s), "do_step": [controller s, plant s]}.
  bench_fmpy_loop.py simulate FMU STOP H OUT.csv
      `fmpy.simulate_fmu(FMU, stop_time=STOP, output_interval=H)` then `write_csv(OUT.csv)`, the
      work of `harness simulate FMU --stop-time STOP --output-interval H -o OUT.csv`. Prints
      {"rows", "simulate" (s), "write_csv" (s), "total" (s)}, timed inside Python (the
      interpreter's start and fmpy's import are not in it).
"""

import json, sys, time

if len(sys.argv) == 6 and sys.argv[1] == "simulate":
    from fmpy import simulate_fmu
    from fmpy.util import write_csv

    fmu, stop, h, out = sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
    pc = time.perf_counter
    t0 = pc()
    result = simulate_fmu(fmu, stop_time=stop, output_interval=h)
    t1 = pc()
    write_csv(out, result)
    t2 = pc()
    print(json.dumps({"rows": len(result), "simulate": t1 - t0, "write_csv": t2 - t1, "total": t2 - t0}))
    sys.exit(0)

from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave

ctrl_path, plant_path, controller, steps, h = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
MEAS = ["x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r"]
CMD = ["T", "tau_phi", "tau_theta", "tau_psi"]

def load(path, name, ints):
    md = read_model_description(path)
    d = extract(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    s.setupExperiment(startTime=0.0, stopTime=steps * h)
    for n, v in ints.items():
        s.setInteger([vr[n]], [v])
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s, vr

c, cv = load(ctrl_path, "controller", {"controller": controller, "tuning": 1})
p, pv = load(plant_path, "plant", {"wind_model": 1})
p_meas = [pv[n] for n in MEAS]; c_meas = [cv[n] for n in MEAS]
c_cmd = [cv[n] for n in CMD]; p_cmd = [pv[n] for n in CMD]
ds = [0.0, 0.0]
pc = time.perf_counter
t0 = pc()
for k in range(steps):
    t = k * h
    c.setReal(c_meas, p.getReal(p_meas))
    a = pc(); c.doStep(currentCommunicationPoint=t, communicationStepSize=h); ds[0] += pc() - a
    p.setReal(p_cmd, c.getReal(c_cmd))
    a = pc(); p.doStep(currentCommunicationPoint=t, communicationStepSize=h); ds[1] += pc() - a
total = pc() - t0
for s in (c, p):
    s.terminate(); s.freeInstance()
print(json.dumps({"steps": steps, "total": total, "do_step": ds}))
