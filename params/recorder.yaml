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
    # time). A SIGKILL loses what came after the last flush: at most this much of what the
    # recorder had written, plus what was still in flight to it or waiting for the slowest
    # topic of its step (a few ms of sim on the loopback). Half a second keeps the whole
    # loss under the 1 s that README promises (a test saw 1.004 s lost at a 1 s period).
    flush_period_s: 0.5
    # Target uncompressed chunk size [bytes].
    chunk_size_bytes: 1048576
    # zstd or none.
    compression: zstd
