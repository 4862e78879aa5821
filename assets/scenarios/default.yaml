# Scenario presets for covlm_mj.sim.scenarios.make_scenario: name -> {type: <registered scenario>, <field>: value}.
# Ranges are [lo, hi] (drawn per episode from the env's seed) or a single number. Pass your own file with
# make_scenario("path/to/file.yaml:preset") (or just the path when it holds one preset).
cut_in_default: {type: cut_in}
cut_in_close: {type: cut_in, lead_m: [6, 8], change_m: 10, cut_speed_factor: 0.6}
cut_in_slow: {type: cut_in, cut_speed_factor: 0.5, release_s: 8}
pedestrian_default: {type: pedestrian_stepping_out}
pedestrian_late: {type: pedestrian_stepping_out, trigger_m: [10, 15], walk_speed_mps: [1.8, 2.5]}
stopped_vehicle_default: {type: stopped_vehicle}
stopped_vehicle_near: {type: stopped_vehicle, distance_m: [40, 60], wait_s: 5}
oncoming_turn_default: {type: oncoming_turn}
oncoming_turn_fast: {type: oncoming_turn, npc_speed_mps: [9, 11]}
construction_default: {type: construction}
red_light_runner_default: {type: red_light_runner}
random_default: {type: random}
random_vehicles: {type: random, choices: [cut_in, stopped_vehicle, oncoming_turn]}
random_stopped: {type: random, choices: [stopped_vehicle, pedestrian_stepping_out, oncoming_turn], weights: [2, 1, 1]}
