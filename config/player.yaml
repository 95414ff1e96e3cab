# Parameters of the player node (ros2 run grf_modal player --ros-args --params-file config/player.yaml)
player:
  ros__parameters:
    file: ''  # recording to play (.csv, .mot, .sto, .c3d, bag); '' = the bundled treadmill data
    plate: ''  # one plate of a multi-plate recording: CSV, a vertical force column (fz_belt1); OpenSim, a vertical force column (r_ground_force_vy); C3D, a plate index (0, 1, ...); MCAP bag, a WrenchStamped topic; '' = the file's vertical force (plates summed)
    rate: 1.0  # playback speed factor (1 = real time at the file rate; 0 = as fast as possible); >= 0
    loop: false  # start again at the end (stamps keep increasing by the recording length)
    start_delay_s: 0.0  # seconds to wait before the first sample (s); >= 0
    start_offset_s: 0.0  # added to the data time for header.stamp (s); >= 0
    wait_for_subscribers: 1  # wait until this many subscriptions have matched (0 = no wait); >= 0
    wait_timeout_s: 15.0  # give up waiting for subscribers after this long (s); > 0
    frame_id: 'force_plate'  # header.frame_id of every sample
    qos_depth: 5000  # history depth of the reliable publisher (2.5 s at 2 kHz: a subscriber stalled that long loses no sample); >= 1
    exit_at_end: true  # exit when the recording has been played (ignored with loop)
