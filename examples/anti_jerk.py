"""Anti-jerk: an active shuffle damper designed on the state-space model, then run in the
non-linear simulation.

The controller is the speed-difference feedback of the literature,
``T = T_req - K (omega_e - u omega_w)`` (engine speed against the driven wheels through the
overall ratio ``u``): zero in steady driving and in rigid acceleration, so it acts on the twist
oscillation only. It runs on an engine control unit's 10 ms raster with one sample of torque
delay. ``K`` is chosen on the full model linearised at 5 m/s in first gear, discretised with the
zero-order hold (python-control), as the gain that damps the shuffle pole most. Then tip-in
(to 150 N*m) and tip-out (to the drag torque) run on the non-linear vehicle - backlash, clutch,
DMF curve and tire relaxation active - with and without the controller, for the original vehicle
and the two palliation measures of the paper (mod1, mod2): the first peak-to-peak of the
acceleration and the time to 90 % of the requested acceleration.
"""

from drivetrain.response.antijerk import design_speed_damper
from drivetrain.simulation import TipIn, TipOut, simulate
from drivetrain.simulation.control import response_metrics, simulate_controlled
from drivetrain.vehicles import load_vehicle

car = load_vehicle("reference-6cyl")
variants = {"original": car, "mod1": car.modify("mod1"), "mod2": car.modify("mod2")}

print("design on the linearised model (gear 1, 5 m/s, T_s = 10 ms, 1 sample delay):")
designs = {}
for name, vehicle in variants.items():
    design = designs[name] = design_speed_damper(vehicle, 1, vehicle_speed=5.0)
    print(f"  {name:8s} " + design.summary()[0])
poles = designs["original"].poles
slow = sorted((p for p in poles if p.imag >= 0 and abs(p) > 1e-3), key=abs)[:4]
print("  closed-loop poles (original, slowest, 1/s):",
      ", ".join(f"{p.real:.1f}{p.imag:+.1f}j" for p in slow))

manoeuvres = {"tip-in": (TipIn(gear=1, vehicle_speed=5.0, torque=150.0, duration=2.5), 0.5),
              "tip-out": (TipOut(gear=1, vehicle_speed=5.0, torque_before=100.0,
                                 duration=2.5), 0.5)}
print("\nnon-linear (backlash, clutch, DMF, tire relaxation): first peak-to-peak [m/s^2] and "
      "time to 90 % of the requested acceleration [ms]")
for name, vehicle in variants.items():
    full = vehicle.with_nonlinear_elements()
    for label, (manoeuvre, t_event) in manoeuvres.items():
        row = []
        for run in (simulate(full, manoeuvre),
                    simulate_controlled(full, manoeuvre, designs[name].controller())):
            m = response_metrics(run.time, run.dataset["acceleration"].values, t_event)
            row.append(f"{m['peak_to_peak']:6.3f} m/s^2 {m['t90'] * 1e3:6.0f} ms")
        print(f"  {name:8s} {label:8s} without: {row[0]}   with: {row[1]}")
