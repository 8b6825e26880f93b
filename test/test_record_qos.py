"""config/record_qos.yaml is a rosbag2 QoS override file for every data topic."""

from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros
pytest.importorskip('rclpy')

from fullcar_sim.nodes.messages import OUTPUT_TOPICS, ROAD_TOPIC  # noqa: E402
from fullcar_sim.nodes.ros_common import DATA_DEPTH, DATA_QOS  # noqa: E402


def test_the_overrides_cover_the_data_topics_with_the_writers_history():
    overrides = yaml.safe_load((Path(__file__).resolve().parent.parent / 'config'
                                / 'record_qos.yaml').read_text())
    assert set(overrides) == {'/' + t for t in (*OUTPUT_TOPICS, ROAD_TOPIC)}
    for topic, profile in overrides.items():
        assert profile == {'history': 'keep_last', 'depth': DATA_DEPTH,
                           'reliability': DATA_QOS.reliability.name.lower(),
                           'durability': DATA_QOS.durability.name.lower()}, topic
