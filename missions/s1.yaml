# Scenario 1: obstacle avoidance. 3 UAVs fly through an obstacle field to a goal region.
# Schema: uavbridge/mission.py. Units: env units (u), s, deg; 1 u = 250 m.
name: s1
description: "Scenario 1: obstacle avoidance. 3 UAVs fly through an obstacle field to a goal region."
seed: 1
world:
  bounds: {x: [-1.0, 1.0], y: [-1.0, 1.0]}
  dt: 0.5              # s per env step (the bridge's decision period)
  max_steps: 200       # paper: STEPS = 200
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}   # PX4's default SITL home
  metres_per_unit: 250.0
  altitude: 60.0       # cruise, metres above the origin
uav:
  count: 3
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
  count: 1
  radius: 0.035
  min_speed: 0.0
  max_speed: 0.0           # static
  max_accel: 0.01
  max_turn_rate_deg: 45
  spawn: {x: [-0.4, 0.4], y: [0.6, 0.7]}
  motion: {model: static}
obstacles:
  fixed:
    - {x: -0.45, y: -0.05, radius: 0.12}
    - {x: 0.0, y: 0.15, radius: 0.14}
    - {x: 0.45, y: -0.05, radius: 0.12}
  random:
    count: 4
    radius: [0.06, 0.1]
    region: {x: [-0.85, 0.85], y: [-0.5, 0.35]}
    clearance: 0.08
task:
  kind: reach
  uavs_per_target: 3
  ring: {inner: 0.0, outer: 0.4}
  angle_tolerance_deg: 360
  hold_steps: 1
rewards:            # paper Table II
  task_completion: 10.0
  target_detection: 1.0
  step: -0.1
  collision: -1.0
  out_of_bounds: -1.0
  on_failure: end       # a fixed wing that hits something is lost (docs/design.md)
  failure_penalty: -9.9 # step·γ/(1−γ) at γ 0.99: failing never beats flying on
