# QoS overrides for `ros2 bag record` and `ros2 bag play` of a fullcar_sim car:
#   ros2 bag record --qos-profile-overrides-path config/record_qos.yaml /body/odom ...
#   ros2 bag play BAG --qos-profile-overrides-path config/record_qos.yaml
# rosbag2 asks for keep-last 10 unless told otherwise.  A recorder that joins after
# the run has started gets the writers' history (transient-local) into that queue,
# and keeps only the newest 10 of it: early samples are lost.  A depth of the
# writers' history (1100, fullcar_sim.ros_common.DATA_DEPTH) keeps them all.
# For a car in a namespace, prefix each name: /car2/body/odom, ...
/road/heights: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/body/odom: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/body/imu: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/body/attitude: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/suspension/travel: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/tire/deflection: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/motor/travel: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/suspension/actuator: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/wheel/state: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/tire/force: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/tire/slip: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/wheel/torque: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
/driver/demand: {history: keep_last, depth: 1100, reliability: reliable, durability: transient_local}
