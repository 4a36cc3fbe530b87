# Point-mass world 5: s5's task (9 UAVs encircle 3 moving targets, allocation
# learned) with the holonomic point masses of the paper's MPE world and its Table IV
# values. Schema: uavbridge/mission.py.
# Units: env units (u), s, deg. Env only (the SITL flies fixed wings).
name: p5
description: "Point-mass world 5: s5's task, 9 holonomic point masses vs 3 moving targets (paper Table IV)."
seed: 5
world:
  bounds: {x: [-1.2, 1.2], y: [-1.2, 1.2]}   # as s5: 9 UAVs and 3 rings need room
  dt: 0.1              # MPE's step
  max_steps: 200       # paper: STEPS = 200
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}
  metres_per_unit: 250.0
  altitude: 60.0
uav:
  model: point_mass    # holonomic, no turn-rate limit, can stop (sim/vehicle.py)
  count: 9
  radius: 0.035        # Table IV r_S
  min_speed: 0.0
  max_speed: 0.5       # Table IV v
  max_accel: 0.5       # Table IV a
  max_turn_rate_deg: 720  # unused by a point mass
  detection_radius: 0.5   # Table IV's r_d = r_S × d = 0.07 would see nothing (as s3)
  view_angle_deg: 120     # Table IV c
  spawn: {x: [-1.0, 1.0], y: [-1.15, -0.85]}
  spawn_heading_deg: 90
targets:
  count: 3
  radius: 0.035        # Table IV r_T
  min_speed: 0.0
  max_speed: 0.125     # Table IV's 0.5 equals the UAVs' (no UAV could catch up): s3's ratio 1/4
  max_accel: 0.125
  max_turn_rate_deg: 45
  spawn: {x: [-0.9, 0.9], y: [0.0, 0.9]}
  # targets steer apart under 0.75 u, so every ring can be flown (as s5)
  motion: {model: random_waypoints, region: {x: [-0.9, 0.9], y: [0.0, 0.9]}, waypoint_radius: 0.05,
           separation: 0.75}
obstacles:
  random:
    count: 5
    radius: [0.2, 0.2]   # Table IV r_O
    region: {x: [-1.0, 1.0], y: [-0.65, -0.1]}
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
apf:                # s5's field: ring-mates and the other ring's UAVs pass close
  repulsion: 0.002
  d0_uav: 0.25
