# A task every learner must learn quickly (tests/test_learners_learn.py): one point mass
# reaches one static goal region. Short horizon, no obstacles, failures not terminal.
name: reach
description: "One point mass reaches one static goal region in 25 steps (the learning test)."
seed: 1
world:
  bounds: {x: [-1.0, 1.0], y: [-1.0, 1.0]}
  dt: 0.2
  max_steps: 25
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}
  metres_per_unit: 250.0
  altitude: 60.0
uav:
  model: point_mass
  count: 1
  radius: 0.035
  min_speed: 0.0
  max_speed: 0.5
  max_accel: 1.0
  max_turn_rate_deg: 720
  detection_radius: 2.0
  view_angle_deg: 360
  spawn: {x: [-0.6, 0.6], y: [-0.6, -0.4]}
  spawn_heading_deg: 90
targets:
  count: 1
  radius: 0.035
  min_speed: 0.0
  max_speed: 0.0
  max_accel: 0.1
  max_turn_rate_deg: 45
  spawn: {x: [-0.6, 0.6], y: [0.1, 0.4]}
  motion: {model: static}
task:
  kind: reach
  uavs_per_target: 1
  ring: {inner: 0.0, outer: 0.25}
  angle_tolerance_deg: 360
  hold_steps: 1
rewards:
  task_completion: 10.0
  target_detection: 0.0
  step: -0.1
  collision: -1.0
  out_of_bounds: -1.0
  on_failure: continue
