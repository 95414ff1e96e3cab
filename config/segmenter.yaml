# Parameters of the segmenter node (ros2 run grf_modal segmenter --ros-args --params-file config/segmenter.yaml)
segmenter:
  ros__parameters:
    touchdown: 60.0  # rise above the baseline that opens a contact (N, or BW); > 0
    liftoff: 30.0  # fall below this above the baseline ends a contact; < touchdown (N, or BW); > 0
    edge: 20.0  # touchdown and liftoff are the crossings of this level above the baseline; < liftoff (N, or BW); > 0
    threshold_unit: 'N'  # thresholds in N, or in multiples of body_weight_N; one of N, BW
    body_weight_N: 0.0  # body weight for BW thresholds (> 0 with 'BW') (N); >= 0
    adapt_to_noise: true  # levels become max(level, k * flight noise SD)
    noise_k_touchdown: 6.0  # k of the touchdown level; > noise_k_liftoff (flight noise SDs); > 0
    noise_k_liftoff: 4.0  # k of the liftoff level (flight noise SDs); > 0
    noise_window: 256  # flight samples in the robust noise estimate (samples); >= 16
    max_smooth_s: 0.005  # longest span of the moving average edges use on white noise (s); >= 0
    warmup_s: 0.02  # stream start measured (baseline, noise) before a contact can open (s); >= 0
    min_contact_s: 0.08  # shorter contacts are rejected as taps (s); > 0
    max_contact_s: 1.0  # longer contacts are rejected (standing, walking); > min_contact_s (s); > 0
    min_flight_s: 0.03  # a touchdown needs this much flight since the last liftoff (s); >= 0
    liftoff_confirm_s: 0.005  # the force must stay below liftoff this long after the edge; < min_flight_s (s); >= 0
    guard_s: 0.015  # flight samples this close to an edge do not update the baseline; >= liftoff_confirm_s (s); >= 0
    baseline_tau_s: 0.04  # time constant of the flight baseline average (s); > 0
    pretrigger_s: 0.1  # history kept to refine a touchdown back to the baseline (s); > 0
    max_gap_samples: 5  # longest gap inside a contact that is interpolated (samples); >= 0
    restart_jump_s: 1.0  # a stamp this far back restarts the stream, e.g. a looped bag (s); > 0
    saturation_N: 1000000000000.0  # samples at or above this are flagged saturated (a finite default: ROS parameters have no inf) (N); > 0
    max_abs_N: 50000.0  # samples beyond +-this are dropped as impossible (a glitch, a wrong unit: beyond any plate's range) (N); > 0
    drift_warn_N: 50.0  # baseline change between stances that flags drift (N); > 0
    initial_baseline_N: 0.0  # offset assumed to judge whether the stream starts loaded (N)
    foot: 0  # 0: feet by alternation; 1 or 2: every stance is this foot (a plate or belt under one foot); one of 0, 1, 2
    rate_hz: 0.0  # nominal sample rate; 0 = estimated from the stamps (Hz); >= 0
    qos_depth: 5000  # history depth of the wrench subscription (2.5 s at 2 kHz: a stall that long loses no sample); >= 1
    publish_partial: true  # publish stances cut by the start or end of the stream (flagged)
    publish_tentative: true  # publish each stance on stance/tentative when its force reaches the edge, before its liftoff is confirmed (the decomposer fits it meanwhile)
