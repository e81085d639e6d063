# Every fault the injector holds (pending and active), published on every change (transient-local).
std_msgs/Header header
Fault[] faults
