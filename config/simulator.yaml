# Parameters of the simulator node (ros2 run grf_modal simulator --ros-args --params-file config/simulator.yaml)
simulator:
  ros__parameters:
    mode: 'compare'  # 'compare': an LPM beside each measured stance; 'runner': a synthetic stream; one of compare, runner
    model: 'lpm3_soft'  # LPM of the catalogue (grf-modal models lists them), or 'identified': the two-mass LPM identified from each stance's modes; one of alexander, azm5_hard, azm5_soft, clark, lpm3_hard, lpm3_soft, lpm3_table12, lpm3_table21, nigg_liu_hard, nigg_liu_soft, spring_mass, spring_mass_2d, verheul, identified
    fit: false  # compare mode: fit the model's free parameters to each stance
    body_mass_kg: 75.08  # runner body mass for fitted models (kg); > 0
    step_frequency_hz: 2.0  # runner mode: steps per second (2 leaves a flight after the longest catalogue stance, 0.44 s) (Hz); > 0
    sample_rate_hz: 1000.0  # runner mode: force-plate sample rate (Hz); > 0
    n_steps: 20  # runner mode: number of stances to publish; >= 1
    noise_N: 0.0  # runner mode: white noise SD added to every sample (N); >= 0
    seed: 0  # runner mode: noise seed
    rate: 1.0  # runner mode: speed factor (1 = real time); >= 0
    frame_id: 'force_plate'  # header.frame_id of published wrenches
    wait_for_subscribers: 0  # runner mode: wait for this many subscriptions first; >= 0
    qos_depth: 1000  # history depth of the reliable wrench publishers; >= 1
