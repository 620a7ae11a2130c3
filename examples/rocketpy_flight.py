#!/usr/bin/env python3
"""Drives mixlogic along a sounding-rocket flight simulated by RocketPy.

RocketPy (https://github.com/RocketPy-Team/RocketPy) flies a rocket with a gimbaled solid
motor (an inline thrust curve, burnout at 3.9 s), four control fins and the standard
atmosphere, from rail exit to apogee; nothing is downloaded. At every 0.1 s the script reads
the flight condition off the simulation (dynamic pressure, mass, CG, inertia, thrust) and
sends the whole trajectory to mixlogic as one batch of merge patches:

- burnout is `thrust: 0`: the motor's gimbal rows stay in Kmix as exact zeros (`off`), so
  the matrix keeps its 6 x 3 shape along the whole flight;
- the fins' control derivatives are stated once, about a fixed moment reference point (the
  nose tip), and mixlogic transfers them to the CG of every point (`moment_reference`);
- the answer carries only what the tool needs (`?fields=matrix,diagnostics`).

It writes a plot (PNG) of the least control authority per axis along the flight: for each
DOF, the largest demand Kmix serves on that axis alone before an effector saturates.

    python3 -m venv target/venv && target/venv/bin/pip install rocketpy matplotlib
    mixlogic serve --addr 127.0.0.1:8080 &
    target/venv/bin/python examples/rocketpy_flight.py --url http://127.0.0.1:8080 \\
        --plot examples/rocketpy_flight_authority.png
"""

import argparse
import json
import math
import sys
import urllib.error
import urllib.request

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from rocketpy import Environment, Flight, Rocket, SolidMotor  # noqa: E402

# The motor's thrust curve, (s, N): an inline table, burnout at 3.9 s.
THRUST_CURVE = [(0.0, 0.0), (0.1, 1800.0), (0.5, 1650.0), (2.0, 1500.0), (3.5, 1350.0), (3.9, 0.0)]
BURNOUT_S = 3.9
# Gimbal and fin limits, degrees.
GIMBAL_MAX_DEG = 4.0
FIN_MAX_DEG = 15.0
# The Mach number the fins' lift slope is taken at (a constant derivative along the flight).
FIN_MACH = 0.5
# Seconds between trajectory points.
STEP_S = 0.1


def simulate():
    """The RocketPy rocket, its motor and fins, and the flight from the rail to apogee."""
    environment = Environment(latitude=32.99, longitude=-106.97, elevation=1400)
    environment.set_atmospheric_model(type="standard_atmosphere")
    motor = SolidMotor(
        thrust_source=THRUST_CURVE,
        burn_time=BURNOUT_S,
        dry_mass=1.8,
        dry_inertia=(0.125, 0.125, 0.002),
        nozzle_radius=0.033,
        throat_radius=0.011,
        grain_number=5,
        grain_density=1815,
        grain_outer_radius=0.033,
        grain_initial_inner_radius=0.015,
        grain_initial_height=0.12,
        grain_separation=0.005,
        grains_center_of_mass_position=0.397,
        center_of_dry_mass_position=0.317,
        nozzle_position=0,
        coordinate_system_orientation="nozzle_to_combustion_chamber",
    )
    # Rocket coordinates run from tail to nose: the body x axis of mixlogic (forward).
    rocket = Rocket(
        radius=0.0635,
        mass=14.4,
        inertia=(6.3, 6.3, 0.034),
        power_off_drag=0.5,
        power_on_drag=0.5,
        center_of_mass_without_motor=0,
        coordinate_system_orientation="tail_to_nose",
    )
    motor_position = -1.255
    rocket.add_motor(motor, position=motor_position)
    nose = rocket.add_nose(length=0.55829, kind="vonKarman", position=1.278)
    fin_position = -1.04956
    fins = rocket.add_trapezoidal_fins(
        n=4, root_chord=0.120, tip_chord=0.060, span=0.110, position=fin_position
    )
    flight = Flight(
        rocket=rocket,
        environment=environment,
        rail_length=5.2,
        inclination=85,
        heading=0,
        terminate_on_apogee=True,
    )
    geometry = {
        "nozzle_x": motor_position,
        "nose_tip_x": 1.278,
        # The fins reach aft of their leading edge; their centre of pressure lies cpz behind
        # it, at the spanwise station cpr from the body axis.
        "fin_cp_x": fin_position - fins.cpz,
        "fin_cp_r": rocket.radius + fins.span / 2.0,
        "fin_lift_slope": fins.clalpha_single_fin(FIN_MACH),
    }
    del nose
    return rocket, motor, flight, geometry


def fin_surfaces(geometry, reference_x, reference_length):
    """The four fins as mixlogic surfaces, their derivatives about the point
    (reference_x, 0, 0): fin k at roll angle 90k degrees deflects to a force along
    (0, -sin phi, cos phi) at its centre of pressure."""
    slope = geometry["fin_lift_slope"]
    x, r = geometry["fin_cp_x"], geometry["fin_cp_r"]
    surfaces = []
    for k in range(4):
        phi = math.radians(90.0 * k)
        force = (0.0, -slope * math.sin(phi), slope * math.cos(phi))
        lever = (x - reference_x, r * math.cos(phi), r * math.sin(phi))
        moment = (
            lever[1] * force[2] - lever[2] * force[1],
            lever[2] * force[0] - lever[0] * force[2],
            lever[0] * force[1] - lever[1] * force[0],
        )
        surfaces.append(
            {
                "name": f"Fin-{k + 1}",
                "max_deflection_deg": FIN_MAX_DEG,
                "cl": moment[0] / reference_length,
                "cm": moment[1] / reference_length,
                "cn": moment[2] / reference_length,
                "ca": -force[0],
                "cy": force[1],
                "cz": force[2],
            }
        )
    return surfaces


def engine(geometry, thrust):
    """The gimbaled motor at its nozzle; a thrust of 0 is the motor off (burnout)."""
    return {
        "name": "Motor",
        "thrust": thrust,
        "position": [geometry["nozzle_x"], 0.0, 0.0],
        "gimbal": {"kind": "double", "max_pitch_deg": GIMBAL_MAX_DEG, "max_yaw_deg": GIMBAL_MAX_DEG},
    }


def condition(rocket, motor, flight, geometry, t):
    """The merge patch of the flight condition at t: what changes along the flight."""
    thrust = float(motor.thrust(t)) if t < BURNOUT_S else 0.0
    transverse = float(rocket.I_11(t))
    return {
        "mass": float(rocket.total_mass(t)),
        "cg": [float(rocket.center_of_mass(t)), 0.0, 0.0],
        "inertia": {"ixx": float(rocket.I_33(t)), "iyy": transverse, "izz": transverse},
        "aero": {"dynamic_pressure": float(flight.dynamic_pressure(t))},
        "engines": [engine(geometry, max(thrust, 0.0))],
    }


def batch_request(rocket, motor, flight, geometry):
    """The whole flight as one mixlogic batch: a base vehicle and one patch per point."""
    diameter = 2.0 * rocket.radius
    start, end = flight.out_of_rail_time, flight.apogee_time
    times = [start + STEP_S * k for k in range(int((end - start) / STEP_S) + 1)]
    points = [{"t": round(t, 6), "patch": condition(rocket, motor, flight, geometry, t)} for t in times]
    base = dict(points[0]["patch"])
    base.update(
        {
            "title": "RocketPy sounding rocket",
            "aero": {
                "dynamic_pressure": base["aero"]["dynamic_pressure"],
                "reference_area": rocket.area,
                "chord": diameter,
                "span": diameter,
                "moment_reference": [geometry["nose_tip_x"], 0.0, 0.0],
            },
            "surfaces": fin_surfaces(geometry, geometry["nose_tip_x"], diameter),
        }
    )
    return {
        "title": "Sounding rocket, gimbal and fins",
        "dofs": ["roll", "pitch", "yaw"],
        "vehicle": base,
        "points": points,
    }


def mix(url, request):
    """POSTs the batch with `fields=matrix,diagnostics` and returns the answer."""
    body = json.dumps(request).encode()
    http = urllib.request.Request(
        f"{url}/v1/mixing/batch?fields=matrix,diagnostics",
        data=body,
        headers={"content-type": "application/json", "accept": "application/json"},
    )
    try:
        with urllib.request.urlopen(http, timeout=60) as response:
            return json.load(response)
    except urllib.error.HTTPError as error:
        sys.exit(f"mixlogic refused the batch: {error.code} {error.read().decode()}")


def plot(answer, path):
    """The least authority per axis (max_demand, rad/s^2) along the flight, log scale."""
    figure, axes = plt.subplots(figsize=(8, 4.5), dpi=110)
    styles = (("roll", "tab:blue", "-"), ("pitch", "tab:orange", "-"), ("yaw", "tab:green", ":"))
    for dof, colour, line in styles:
        points = [
            (point["t"], point["diagnostics"]["max_demand"][dof])
            for point in answer["results"]
            if "diagnostics" in point
        ]
        axes.semilogy(
            [t for t, _ in points], [d for _, d in points], line, label=dof, color=colour, linewidth=2
        )
    axes.axvline(BURNOUT_S, color="grey", linestyle="--", linewidth=1)
    axes.annotate("burnout (thrust 0)", (BURNOUT_S, axes.get_ylim()[1]), xytext=(4, -12),
                  textcoords="offset points", color="grey", fontsize=9)
    axes.set_xlabel("time, s (rail exit to apogee; pitch and yaw coincide: the rocket is axisymmetric)")
    axes.set_ylabel("max demand before saturation, rad/s²")
    axes.set_title("Control authority along a RocketPy flight (gimbal + 4 fins, mixlogic Kmix)")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend()
    figure.tight_layout()
    figure.savefig(path)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="http://127.0.0.1:8080", help="mixlogic's address")
    parser.add_argument("--plot", default="rocketpy_flight_authority.png", help="the PNG to write")
    arguments = parser.parse_args()
    rocket, motor, flight, geometry = simulate()
    request = batch_request(rocket, motor, flight, geometry)
    answer = mix(arguments.url.rstrip("/"), request)
    summary = answer["summary"]
    results = answer["results"]
    shapes = {(len(p["matrix"]), len(p["matrix"][0])) for p in results if "matrix" in p}
    refused = [p["t"] for p in results if "error" in p]
    print(
        f"{summary['points']} points from t = {results[0]['t']:.2f} s to {results[-1]['t']:.2f} s, "
        f"Kmix {sorted(shapes)}, {summary['refused']} refused {refused[:5]}, "
        f"flags {summary['flags']}"
    )
    for dof, least in summary["least_authority"].items():
        print(f"  least {dof} authority {least['max_demand']:.4g} rad/s^2 at t = {least['t']:.2f} s")
    if shapes != {(6, 3)} or refused:
        sys.exit("expected a 6 x 3 Kmix at every point")
    off_rows = [p for p in results if p["t"] > BURNOUT_S and any(any(row) for row in p["matrix"][:2])]
    if off_rows:
        sys.exit(f"the gimbal rows after burnout are not zero at t = {off_rows[0]['t']}")
    plot(answer, arguments.plot)
    print(f"wrote {arguments.plot}")


if __name__ == "__main__":
    main()
