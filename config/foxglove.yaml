# Parameters of the foxglove node (ros2 run grf_modal foxglove --ros-args --params-file config/foxglove.yaml)
foxglove:
  ros__parameters:
    address: '127.0.0.1'  # interface the WebSocket server listens on (0.0.0.0 = every interface)
    port: 8765  # TCP port of the WebSocket server (0 = any free port, logged); in [0, 65535]
    topics: ['/force_plate/wrench', '/model/wrench', '/lpm/wrench', '/stance/window', '/stance/modes', '/lpm/comparison', '/runner/modes', '/diagnostics']  # topics to forward (absolute names); ones outside the pipeline are typed from the graph once they appear
    qos_depth: 1000  # history depth of the stream subscriptions; >= 1
