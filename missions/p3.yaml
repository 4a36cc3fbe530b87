# Point-mass world 3: s3's task (3 UAVs encircle 1 moving target) with the holonomic point
# masses of the paper's MPE world and its Table IV values. Schema: uavbridge/mission.py.
# Units: env units (u), s, deg. Env only (the SITL flies fixed wings).
name: p3
description: "Point-mass world 3: s3's task, 3 holonomic point masses vs 1 moving target (paper Table IV)."
seed: 3
world:
  bounds: {x: [-1.0, 1.0], y: [-1.0, 1.0]}
  dt: 0.1              # MPE's step
  max_steps: 200       # paper: STEPS = 200
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}
  metres_per_unit: 250.0
  altitude: 60.0
uav:
  model: point_mass    # holonomic, no turn-rate limit, can stop (sim/vehicle.py)
  count: 3
  radius: 0.035        # Table IV r_S
  min_speed: 0.0
  max_speed: 0.5       # Table IV v
  max_accel: 0.5       # Table IV a
  max_turn_rate_deg: 720  # unused by a point mass
  detection_radius: 0.5   # Table IV's r_d = r_S × d = 0.07 would see nothing (as s3)
  view_angle_deg: 120     # Table IV c
  spawn: {x: [-0.8, 0.8], y: [-0.95, -0.8]}
  spawn_heading_deg: 90
targets:
  count: 1
  radius: 0.035        # Table IV r_T
  min_speed: 0.0
  max_speed: 0.125     # Table IV's 0.5 equals the UAVs' (no UAV could catch up): s3's ratio 1/4
  max_accel: 0.125
  max_turn_rate_deg: 45
  spawn: {x: [-0.55, 0.55], y: [0.1, 0.6]}
  motion: {model: random_waypoints, region: {x: [-0.55, 0.55], y: [0.1, 0.6]}, waypoint_radius: 0.05}
obstacles:
  random:
    count: 3
    radius: [0.2, 0.2]   # Table IV r_O
    region: {x: [-0.85, 0.85], y: [-0.5, -0.05]}
    clearance: 0.05
task:
  kind: encircle
  uavs_per_target: 3
  ring: {inner: 0.12, outer: 0.28}
  angle_tolerance_deg: 25
  hold_steps: 5
rewards:            # paper Table II; MPE: a collision is penalized, not terminal
  task_completion: 10.0
  target_detection: 1.0
  step: -0.1
  collision: -1.0
  out_of_bounds: -1.0
  on_failure: continue
