# The recorder node writes the run as a rosbag2 bag (metadata.yaml + MCAP). The launcher
# starts it with --record DIR, which sets output_dir.
recorder:
  ros__parameters:
    # The bag directory to create; it must not exist, or be empty.
    output_dir: ""
    # Topics to record; empty: all of the graph's (road_profile, car_state,
    # damper_command, damper_state, /clock).
    topics: []
    # A chunk is closed and written out every this much sim time [s] (wall time in real
    # time): after a SIGKILL at most this much of the run is lost.
    flush_period_s: 1.0
    # Target uncompressed chunk size [bytes].
    chunk_size_bytes: 1048576
    # zstd or none.
    compression: zstd
