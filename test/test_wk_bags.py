"""End to end: `fullcar-sim analyze` of bags of pure vertical sines that another
writer wrote (rosbags, no ROS), sampled at 100 Hz, weighs them as ISO 2631-1's table."""

import json

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from fullcar_sim.app.cli import main
from fullcar_sim.core.config.corners import CORNERS
from fullcar_sim.core.vehicle.model import GRAVITY

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
#: ISO 2631-1 Table 3, Wk (x 1000), at the issue's frequencies.
TABLE = {4.0: 967, 12.5: 902, 20.0: 636, 31.5: 405}
RATE, SECONDS, AMPLITUDE = 100, 60.0, 0.5


def header(stamp_ns):
    return T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=stamp_ns // 10**9,
                                               nanosec=stamp_ns % 10**9),
        frame_id='base_link')


def vector(x=0.0, y=0.0, z=0.0):
    return T['geometry_msgs/msg/Vector3'](x=x, y=y, z=z)


def messages(stamp_ns, accel):
    """The five output messages of a body at rest but for a vertical acceleration."""
    still = np.zeros(4)
    quaternion = T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)
    twist = T['geometry_msgs/msg/Twist'](linear=vector(), angular=vector())
    pose = T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
                                       orientation=quaternion)
    odom = T['nav_msgs/msg/Odometry'](
        header=header(stamp_ns), child_frame_id='base_link',
        pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=np.zeros(36)),
        twist=T['geometry_msgs/msg/TwistWithCovariance'](twist=twist, covariance=np.zeros(36)))
    imu = T['sensor_msgs/msg/Imu'](
        header=header(stamp_ns), orientation=quaternion, orientation_covariance=np.zeros(9),
        angular_velocity=vector(), angular_velocity_covariance=np.zeros(9),
        linear_acceleration=vector(z=GRAVITY + accel),
        linear_acceleration_covariance=np.zeros(9))
    attitude = T['geometry_msgs/msg/Vector3Stamped'](header=header(stamp_ns), vector=vector())

    def joints(effort):
        return T['sensor_msgs/msg/JointState'](header=header(stamp_ns), name=list(CORNERS),
                                               position=still, velocity=still, effort=effort)
    return {'/body/odom': odom, '/body/imu': imu, '/body/attitude': attitude,
            '/suspension/travel': joints(still), '/tire/deflection': joints(np.full(4, 3000.0))}


def write_sine_bag(path, frequency):
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connections = {}
    for k in range(int(SECONDS * RATE) + 1):
        stamp = k * 10**9 // RATE
        accel = AMPLITUDE * np.sin(2 * np.pi * frequency * k / RATE)
        for topic, message in messages(stamp, accel).items():
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, message.__msgtype__,
                                                           typestore=STORE)
            writer.write(connections[topic], stamp,
                         STORE.serialize_cdr(message, message.__msgtype__))
    writer.close()


@pytest.mark.parametrize('frequency', sorted(TABLE))
def test_analyze_weighs_sines_at_100_hz_as_the_iso_table(tmp_path, frequency):
    bag = tmp_path / 'bag'
    write_sine_bag(bag, frequency)
    assert main(['analyze', str(bag), '--output', str(tmp_path / 'out'), '-p',
                 f'duration:={SECONDS}', '-p', f'publish_rate:={RATE}']) == 0
    metrics = json.loads((tmp_path / 'out' / 'metrics.json').read_text())['metrics']
    assert metrics['rms_body_accel'] == pytest.approx(AMPLITUDE / np.sqrt(2), rel=1e-3)
    ratio = metrics['rms_body_accel_wk'] / metrics['rms_body_accel']
    assert ratio == pytest.approx(TABLE[frequency] / 1000.0, rel=0.01)
