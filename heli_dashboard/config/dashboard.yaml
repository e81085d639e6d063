# heli_dashboard defaults (ROS 2 params file). Units SI, angles in rad, times in s.
# A viewer, not a loop node: normal scheduling always, best-effort keep-last-1 readers of the
# loop's topics (the writers never wait for it), the web server in a thread of its own.
heli_dashboard:
  ros__parameters:
    http:
      host: 127.0.0.1       # address the page is served on; 0.0.0.0 lets anyone on the network inject faults (warned)
      port: 8080            # TCP port of the page (1-65535)
      allowed_hosts: []     # extra Host names the page may be opened by (e.g. a DNS name of this machine); loopback names always
    page:
      rate: 30.0            # Hz: how often the newest sample of each topic is read and sent to the open pages (decimation; 5-60)
      window: 20.0          # s of plant time the charts show (2-300)
    stale_after: 0.5        # s without a node's data before the page says it is missing (0.05-10)
    markers:
      rate: 20.0            # Hz: /heli/markers from the ground truth (visualization_msgs/MarkerArray, frame world); 0 = off; at most 30
      frame: world          # frame_id of the markers
    # Voltage limits drawn on the voltage chart: the sim's model.v_max_p / model.v_max_y.
    v_max:
      pitch: 24.0           # V
      yaw: 15.0             # V
    inject_timeout: 5.0     # s to wait for the injector's answer to an inject or clear (0.5-60)
