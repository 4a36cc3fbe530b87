# s5_aerosonde: s5 for the JSBSim Aerosonde (sim/aircraft/aerosonde), which cannot fly
# s5's 9-20 m/s: its 1 g minimum is about 17 m/s (13.5 kg on 0.55 m^2) and the turns
# at the bank limit need margin above that. Only the uav: speed, acceleration, turn
# and bank limits differ from s5.yaml: 20-30 m/s, 2 m/s^2 (about its full-throttle
# acceleration in level flight), 45 deg bank, 30 deg/s.
# Scenario 5: 9 UAVs vs 3 moving targets; allocation is learned (paper Table V).
# Schema: uavbridge/mission.py. Units: env units (u), s, deg; 1 u = 250 m.
name: s5_aerosonde
description: "Scenario 5: 9 UAVs vs 3 moving targets; allocation is learned (paper Table V); speed limits of the JSBSim Aerosonde."
seed: 5
world:
  bounds: {x: [-1.2, 1.2], y: [-1.2, 1.2]}   # larger: 9 UAVs and 3 rings need room
  dt: 0.5              # s per env step (the bridge's decision period)
  max_steps: 200       # paper: STEPS = 200
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}   # PX4's default SITL home
  metres_per_unit: 250.0
  altitude: 60.0       # cruise, metres above the origin
uav:
  count: 9
  radius: 0.035        # paper r_s (8.75 m)
  min_speed: 0.08      # 20 m/s
  max_speed: 0.12      # 30 m/s
  max_accel: 0.008     # 2 m/s²
  max_turn_rate_deg: 30
  max_bank_deg: 45
  max_climb_rate: 4.0
  detection_radius: 0.5   # paper r_d = r_s × d = 0.07 would see nothing; 125 m
  view_angle_deg: 120     # paper c
  spawn: {x: [-1.0, 1.0], y: [-1.15, -0.85]}
  spawn_heading_deg: 90   # north, into the field
targets:
  count: 3
  radius: 0.035
  min_speed: 0.0
  max_speed: 0.02        # 5 m/s ground vehicle
  max_accel: 0.01
  max_turn_rate_deg: 45
  # wider than s3/s4's target area: three rings 2 × 0.28 u apart need room (apf expert
  # success 0.14 with x [-0.7, 0.7], y [0.1, 0.75]; 0.27 with this one)
  spawn: {x: [-0.9, 0.9], y: [0.0, 0.9]}
  # targets steer apart under 0.75 u, so they stay about 2 × ring.outer apart and every
  # ring can be flown (a UAV counts for its nearest target); apf expert, 1000 episodes
  # seed 7: 0.738 / 111.6 -> 0.792 / 84.5
  motion: {model: random_waypoints, region: {x: [-0.9, 0.9], y: [0.0, 0.9]}, waypoint_radius: 0.05,
           separation: 0.75}
obstacles:
  random:
    count: 5
    radius: [0.06, 0.12]
    region: {x: [-1.0, 1.0], y: [-0.65, -0.1]}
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
  # 0.35 u apart, and UAVs of neighbouring rings pass close: a steep repulsion threw them
  # out of the band (apf, 1000 episodes seed 8: 0.012 / 0.15 -> 0.808 / 80.4 steps,
  # 0.002 / 0.25 -> 0.837 / 75.6)
  repulsion: 0.002
  d0_uav: 0.25
