"""The ROS 2 nodes (one per module, each with ``main(args=None)``) and what they
share: parameters from the schema, QoS, message conversions, the consumer base."""
