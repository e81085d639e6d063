# heli_record defaults (ROS 2 params file). Times in s on the steady (wall) clock.
heli_record:
  ros__parameters:
    include_prefixes: ['/heli/']   # record every topic whose name starts with one of these
    include_topics: ['/clock']     # and these topics by exact name
    discovery_period: 0.2          # s between polls of the ROS graph for new topics
    flush_period: 1.0              # s between flushes (MCAP chunk closed / sqlite3 commit): what a kill -9 can lose
    qos_depth: 1000                # keep-last depth of every subscription (no drops at 200 Hz bursts)
