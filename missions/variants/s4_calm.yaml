# s4_calm: s4.yaml in calm air, the world of `uavbridge sitl --wind 0 --gusts 0` and of
# `uavbridge demo --fidelity real`. Only world.wind differs: GPS latency and noise and the
# link delay keep their default ranges. name and description stay s4's, so the flight hash
# (mission.py) is s4's and a policy trained here loads as an s4 policy.
# Scenario 4: 6 UAVs vs 2 moving targets; allocation is learned (paper Table V).
# Schema: uavbridge/mission.py. Units: env units (u), s, deg; 1 u = 250 m.
name: s4
description: "Scenario 4: 6 UAVs vs 2 moving targets; allocation is learned (paper Table V)."
seed: 4
world:
  bounds: {x: [-1.0, 1.0], y: [-1.0, 1.0]}
  dt: 0.5              # s per env step (the bridge's decision period)
  max_steps: 200       # paper: STEPS = 200
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}   # PX4's default SITL home
  metres_per_unit: 250.0
  altitude: 60.0       # cruise, metres above the origin
  wind: {speed: 0.0, gusts: 0.0}   # calm air
uav:
  count: 6
  radius: 0.035        # paper r_s (8.75 m)
  min_speed: 0.036     # 9 m/s: a fixed wing cannot hover
  max_speed: 0.08      # 20 m/s
  max_accel: 0.02      # 5 m/s²
  max_turn_rate_deg: 60
  max_bank_deg: 60
  max_climb_rate: 4.0
  detection_radius: 0.5   # paper r_d = r_s × d = 0.07 would see nothing; 125 m
  view_angle_deg: 120     # paper c
  spawn: {x: [-0.8, 0.8], y: [-0.95, -0.8]}
  spawn_heading_deg: 90   # north, into the field
targets:
  count: 2
  radius: 0.035
  min_speed: 0.0
  max_speed: 0.02        # 5 m/s ground vehicle
  max_accel: 0.01
  max_turn_rate_deg: 45
  spawn: {x: [-0.55, 0.55], y: [0.1, 0.6]}
  # targets steer apart under 0.75 u, so they stay about 2 × ring.outer apart and every
  # ring can be flown (a UAV counts for its nearest target)
  motion: {model: random_waypoints, region: {x: [-0.55, 0.55], y: [0.1, 0.6]}, waypoint_radius: 0.05,
           separation: 0.75}
obstacles:
  random:
    count: 4
    radius: [0.06, 0.12]
    region: {x: [-0.85, 0.85], y: [-0.5, -0.05]}
    clearance: 0.1
task:
  kind: encircle
  uavs_per_target: 3
  ring: {inner: 0.12, outer: 0.28}
  angle_tolerance_deg: 25
  hold_steps: 5
rewards:            # paper Table II
  task_completion: 10.0
  target_detection: 1.0
  step: -0.1
  collision: -1.0
  out_of_bounds: -1.0
  on_failure: end       # a fixed wing that hits something is lost (docs/design.md)
  failure_penalty: -9.9 # step·γ/(1−γ) at γ 0.99: failing never beats flying on
apf:                # the potential field (sim/apf.py), Critic2 and the apf expert
  # defaults 0.024 / 0.3 (the fields s1–s3 were trained with). Ring-mates 120° apart are
  # 0.35 u apart, and UAVs of the other ring pass close: a steep repulsion throws them out
  # of the band, so it is weaker and reaches further
  repulsion: 0.006
  d0_uav: 0.25
