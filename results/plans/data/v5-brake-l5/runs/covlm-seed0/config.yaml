method: covlm
preset: fast
run:
  timesteps: 50000
  seed: 0
  n_envs: 4
  out_dir: /work/main/runs/plans/v5-brake-l5/runs
  checkpoint_every: 50000
  checkpoint_minutes: 10.0
  dialogue_sample_every: 50
  device: cpu
  rollout_threads: 1
  update_threads: 2
  vectorize: batched
  worlds_per_process: 0
  physics_threads: 2
env:
  town: carla_town02
  route_length_m:
  - 150.0
  - 400.0
  max_episode_steps: 3000
  success_radius_m: 5.0
  stuck_speed_kmh: 1.0
  stuck_time_s: 45.0
  action_smoothing: 0.0
  initial_speed_kmh: 0.0
  n_waypoints: 15
  maneuver_prior: false
  seg_camera: null
  seg_cell: 4
  camera:
    width: 128
    height: 64
    hfov_deg: 90.0
    mount_height: 1.6
    forward_offset: -0.2
    radius: 1.2
    pitch_deg: 8.0
    zfar: 100.0
    prefix: cam_
  render_backend: null
  traffic:
    density: regular
    n_vehicles: null
    n_pedestrians: null
    jaywalk_rate: null
    idm:
      speed_factor:
      - 0.75
      - 1.0
      time_headway: 1.5
      min_gap: 2.0
      max_accel: 1.5
      comfort_decel: 2.0
      max_decel: 8.0
      delta: 4.0
      lateral_accel: 2.5
    pedestrians:
      speed:
      - 1.2
      - 1.5
      crosswalk_prob: 0.5
      jaywalk_rate: 0.002
      clearance: 12.0
      radius: 0.3
      height: 1.75
    vehicle_size:
    - 4.5
    - 1.8
    - 1.5
    spawn_clearance: 20.0
    spawn_spacing: 10.0
    horizon: 50.0
    update_interval: 2
    collision_radius: 12.0
    lights: auto
  scenario: null
  terminate_on_red_light: false
  seg_light_states: false
  reward:
    min_speed_kmh: 15.0
    max_speed_kmh: 28.8
    target_speed_kmh: 25.0
    max_distance_m: 4.0
    max_std_center_lane_m: 0.4
    max_angle_center_lane_deg: 90.0
    penalty: -10.0
    std_window: 30
    hazard_speed: false
    hazard_decel: 2.5
    hazard_margin_m: 2.0
  world:
    physics:
      timestep: 0.01
      control_hz: 10.0
    car:
      length: 4.5
      width: 1.8
      body_height: 0.75
      ground_clearance: 0.18
      cabin_length: 2.4
      cabin_width: 1.6
      cabin_height: 0.5
      wheelbase: 2.7
      track: 1.55
      wheel_radius: 0.33
      wheel_width: 0.22
      chassis_mass: 1320.0
      wheel_mass: 20.0
      com_x: 0.1
      com_height: 0.42
      max_steer_deg: 35.0
      steer_kp: 1500.0
      max_motor_torque: 700.0
      max_wheel_speed: 60.0
      max_brake_torque: 1100.0
      brake_gain: 400.0
      wheel_damping: 0.5
      suspension_stiffness: 30000.0
      suspension_damping: 2500.0
      suspension_travel: 0.1
      friction: 1.0
      tire_timeconst: 0.05
      rest_sink: 0.007
    scene:
      chunk: 100.0
      ground_margin: 80.0
      road_z: 0.01
      park_z: 0.005
      marking_z: 0.02
      sidewalk_z: 0.15
      marking_width: 0.15
      dash:
      - 3.0
      - 6.0
      edge_inset: 0.25
      znear: 0.1
      zfar: 1500.0
      offscreen:
      - 1920
      - 1080
      skybox: true
      shadows: false
      primitive_slices:
      - 12
      - 6
ppo:
  learning_rate: 0.0003
  learning_rate_end: 1.0e-05
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  n_epochs: 5
  n_steps: 256
  batch_size: 256
  net_arch:
  - 500
  - 300
  features_dim: 256
  log_std_init: -1.2
  log_std_end: null
  log_std_decay_from: 0.0
  normalize_observations: true
consistency:
  coef: 5
  prototypes: relative
  temperature: 0.5
guidance:
  backend: seg
  every_n_steps: 10
  view_width: 256
  view_height: 128
  embedding: minilm
  plan_embedding: true
  route_hint: true
  reasoner: v5
  stop_reference: true
  brake_reference: true
  turn_move_off: true
  model: null
  device: cpu
  dtype: float32
  max_new_tokens: 96
  base_url: null
  timeout_s: 30.0
  connect_timeout_s: 3.0
  deadline_s: 60.0
  breaker_failures: 3
  breaker_cooldown_s: 30.0
  guided_choice: auto
  prompts_file: null
  max_fallback_rate: 0.2
  fallback_window: 100
