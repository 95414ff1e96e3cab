# Parameters of the decomposer node (ros2 run grf_modal decomposer --ros-args --params-file config/decomposer.yaml)
decomposer:
  ros__parameters:
    method: 'joint'  # 'joint': stagewise then joint refinement; 'stagewise': the thesis method; one of joint, stagewise
    publish_model: true  # publish the fitted curve on model/wrench
    frame_id: 'force_plate'  # header.frame_id of model/wrench
    max_nfev: 500  # evaluation budget of each least-squares run; >= 10
    queue_depth: 1000  # windows the subscription holds while the fit kernels load; >= 100
    ledger: ''  # file of the stances published ('' = $ROS_HOME/grf_modal/<node>.ledger, 'none' = memory only)
    prior: 'running'  # 'running': a weak prior toward each foot's consensus; 'none': the free fit; one of running, none
    prior_window: 20  # stances of a foot in its running consensus; >= 1
    prior_min_stances: 5  # a foot is fitted free until it has this many stances (<= prior_window); >= 1
    prior_budget_pct: 0.1  # the most NRMSE (points) the prior may cost a stance against its free fit; > 0
    profile: ''  # a runner profile (grf-modal fit --save-profile): each foot fitted with its saved consensus from the first stance, instead of the running one ('' = none)
    modes: 'auto'  # 'auto': with or without the overdamped mode, by BIC; '3': always three; one of auto, 3
    runner: true  # estimate each foot's runner model and publish it on runner/modes (a worker process)
    runner_window: 60  # a foot's last stances its runner model is estimated from; >= 3
    runner_every: 5  # past its 10th stance, re-estimate a foot's runner model after every this many (and give a stance the estimate this many stances back); >= 1
