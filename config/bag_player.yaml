# Parameters of the bag_player node (ros2 run grf_modal bag_player --ros-args --params-file config/bag_player.yaml)
bag_player:
  ros__parameters:
    bag: ''  # bag directory (rosbag2, metadata.yaml + .mcap files) or a single .mcap file
    rate: 1.0  # replay speed factor (1 = original timing; 0 = as fast as possible); >= 0
    loop: false  # replay again at the end
    topics: ['']  # topics to replay; [''] = all
    start_offset_s: 0.0  # skip this much of the bag from its start (s); >= 0
    clock: false  # publish /clock from the bag time (for use_sim_time nodes)
    wait_for_subscribers: 1  # wait until every replayed topic has this many subscriptions; >= 0
    wait_timeout_s: 15.0  # give up waiting for subscribers after this long (s); > 0
    qos_depth: 1000  # history depth of each reliable publisher; >= 2
    ack_timeout_s: 5.0  # longest wait for subscribers to acknowledge a burst (s); > 0
    exit_at_end: true  # exit when the bag has been replayed (ignored with loop)
