"""Analyse the seed's mass-on-car, solve its inverse model and plot the computed force.

    pip install ./servo-py            # from the repository root
    python servo-py/examples/mass_on_car.py

matplotlib is used if it is installed; otherwise the script prints a few rows.
"""

import os

import servo

here = os.path.dirname(os.path.abspath(__file__))
car = servo.Model.load(os.path.join(here, "..", "..", "models", "mass_on_car.servo"))

analysis = car.analyze()
print(f"realization {analysis['realization']}, relative degree {analysis['relative_degree']}, "
      f"DAE index {analysis['dae_index']}")

run = car.solve({"z": "smoothstep(0.5,2.5,0,10,4)"}, dt=0.01, formulation="projected", method="bdf3")
print(f"{len(run)} rows; largest |F| = {abs(run['F']).max():.4f} N; checks passed: {run.checks_passed}")

try:
    import matplotlib.pyplot as plt
except ImportError:
    for i in range(0, len(run), 200):
        print(f"t = {run.t[i]:5.2f}  F = {run['F'][i]: .5f}")
else:
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True)
    top.plot(run.t, run["x1"] + run["s1"], label="z = x1 + s1")
    top.set_ylabel("z [m]")
    top.legend()
    bottom.plot(run.t, run["F"], label="F")
    bottom.set_xlabel("t [s]")
    bottom.set_ylabel("F [N]")
    bottom.legend()
    fig.savefig("mass_on_car.png")
    print("wrote mass_on_car.png")
