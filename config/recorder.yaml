# Parameters of the recorder node (ros2 run grf_modal recorder --ros-args --params-file config/recorder.yaml)
recorder:
  ros__parameters:
    output: ''  # bag directory to create; '' = grf_modal_<date>_<time> in the working directory
    topics: ['force_plate/wrench', 'model/wrench', 'lpm/wrench', 'stance/window', 'stance/modes', 'lpm/comparison', 'runner/modes']  # topics to record (relative names resolve in the node namespace)
    flush_period_s: 0.5  # close the chunk and flush the file this often: the loss bound on kill (s); in (0, 1]
    qos_depth: 1000  # history depth of each subscription (>= 1000 for 2.5 kHz); >= 1
    max_queued: 100000  # messages waiting for the disk at most (20 s at 5 kHz); more are dropped and counted; >= 1
    discovery_period_s: 0.2  # how often to look for the recorded topics in the graph (s); > 0
