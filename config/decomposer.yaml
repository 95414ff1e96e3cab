# Parameters of the decomposer node (ros2 run grf_modal decomposer --ros-args --params-file config/decomposer.yaml)
decomposer:
  ros__parameters:
    method: 'joint'  # 'joint' (default: stagewise then joint refinement) or 'stagewise' (thesis)
    publish_model: true  # publish the fitted curve on model/wrench
    frame_id: 'force_plate'  # header.frame_id of model/wrench
    max_nfev: 500  # evaluation budget of each least-squares run
