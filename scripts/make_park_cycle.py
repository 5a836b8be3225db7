#!/usr/bin/env python3
"""Write cycles/safari_park.csv: a SYNTHETIC low-speed game-drive cycle (not a measured trace).

A game drive in a park: many stops to watch animals (dwell 3-90 s), gentle launches
(0.4-0.9 m/s^2), cruising at 10-40 km/h on gravel tracks with slow speed wander, some slow
creeping at 5-10 km/h, and braking at 0.5-1.0 m/s^2. Fixed seed: the file is reproducible with
`python3 scripts/make_park_cycle.py > cycles/safari_park.csv`. 1 Hz, speed in km/h, <= 40 km/h.
"""
import math
import random

SEED = 6  # the seed the committed cycle was made with
DURATION_S = 1800
MAX_KMH = 40.0

rng = random.Random(SEED)
speeds = [0.0] * 10  # engine on, pull away after 10 s


def ramp(v_from, v_to, accel_mps2):
    """1 Hz samples from v_from to v_to (km/h) at a constant acceleration, excluding v_from."""
    out = []
    step_kmh = accel_mps2 * 3.6
    v = v_from
    while abs(v_to - v) > step_kmh:
        v += math.copysign(step_kmh, v_to - v)
        out.append(v)
    out.append(v_to)
    return out


while len(speeds) < DURATION_S - 150:
    if rng.random() < 0.2:
        cruise_kmh = rng.uniform(5.0, 10.0)  # creeping up to a sighting
    else:
        cruise_kmh = rng.uniform(15.0, MAX_KMH)
    speeds += ramp(0.0, cruise_kmh, rng.uniform(0.4, 0.9))
    # Cruise with a slow wander (track surface, bends), never above the cap.
    v = cruise_kmh
    for _ in range(rng.randint(8, 45)):
        target = min(MAX_KMH, max(5.0, cruise_kmh + rng.uniform(-4.0, 4.0)))
        v += max(-1.0, min(1.0, target - v)) * 0.5
        speeds.append(v)
    speeds += ramp(v, 0.0, rng.uniform(0.5, 1.0))
    dwell = rng.choice([3, 5, 5, 8, 10, 15, 20, 30, 45, 90])
    speeds += [0.0] * dwell

speeds = speeds[:DURATION_S - 10] + [0.0] * 10
print("# SYNTHETIC low-speed safari/park game-drive cycle, made by scripts/make_park_cycle.py")
print("# (seed %d): not a measured or regulatory trace. <= %.0f km/h, many stops." % (SEED, MAX_KMH))
print("time_s,speed_kmh")
for t, v in enumerate(speeds):
    print("%d,%.2f" % (t, max(0.0, min(MAX_KMH, v))))
