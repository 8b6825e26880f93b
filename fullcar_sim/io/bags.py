"""Reading recorded runs back, for ``fullcar-sim analyze`` and ``compare``
(:mod:`fullcar_sim.app.bag_analysis`).

Works without ROS (the rosbags library reads and deserialises the CDR), on
bags written by the ``recorder`` node and by a real ``ros2 bag record`` of
the contract's topics, in MCAP or sqlite3 storage.  The metrics come from the
same samples and the same function as the analysis node's, so they match its
``metrics.json`` to rounding.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Optional, Sequence

import numpy as np
import yaml

from ..core.config.run_config import RunConfig
from ..core.config.schema import load_yaml, parse_override
from .results import (
    OUTPUT_TOPIC_NAMES,
    SAMPLE_FIELDS,
    output_topic_names,
    sample_values,
    samples_from_table,
    stamp_of,
)

if TYPE_CHECKING:
    from ..core.analysis.metrics import Samples

#: rosbag2 metadata version written (Jazzy's).
BAG_VERSION = 9
#: Custom-data key under which the recorder stores the run's parameters.
PARAMS_KEY = 'fullcar_sim/params'


def offered_qos(profiles: Iterable[Any]) -> list[Any]:
    """rosbag2's ``offered_qos_profiles`` of a topic from its publishers' QoS.

    ``profiles`` are the QoS of the topic's publishers as discovery reports them
    (rclpy's ``TopicEndpointInfo.qos_profile``): history unknown, depth 0, as
    Jazzy's rosbag2 stores them.  Durations are ``(sec, nsec)`` of their
    nanoseconds, so the infinite ones read ``9223372036, 854775807``.
    """
    from rosbags.rosbag2.metadata import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    def time(duration: Any) -> Any:
        return QosTime(*divmod(int(duration.nanoseconds), 1_000_000_000))

    return [Qos(QosHistory.__members__[p.history.name], int(p.depth),
                QosReliability.__members__[p.reliability.name],
                QosDurability.__members__[p.durability.name], time(p.deadline),
                time(p.lifespan), QosLiveliness.__members__[p.liveliness.name],
                time(p.liveliness_lease_duration), bool(p.avoid_ros_namespace_conventions))
            for p in profiles]


class BagError(ValueError):
    """A bag cannot be read; the message says why and what to do."""


@dataclass
class RecordedRun:
    """A bag's samples, its run's configuration and message counts per topic."""

    config: RunConfig
    samples: Samples
    stamps_ns: np.ndarray
    values: np.ndarray
    counts: dict[str, int]


def split_topic(topic: str) -> tuple[str, str]:
    """``(namespace, output topic)`` of a stored output topic name, or ``('', topic)``
    for any other topic.

    rosbag2 stores fully qualified names (``/body/odom``, ``/car2/body/odom``);
    bags of this package's recorder before it did so hold relative ones
    (``body/odom``), which belong to the root namespace ``/``.
    """
    for name in OUTPUT_TOPIC_NAMES:
        if topic == name or topic.endswith('/' + name):
            namespace = '/' + topic[:-len(name)].strip('/')
            return namespace, name
    return '', topic


def normalize_namespace(namespace: str) -> str:
    """``car2``, ``/car2/`` and ``/car2`` are all ``/car2``; empty is ``/``."""
    return '/' + namespace.strip('/')


def choose_namespace(found: Sequence[str], wanted: Optional[str], path: Path) -> str:
    """The namespace of the car to read: ``wanted``, or the only one in the bag."""
    cars = sorted(set(found))
    if wanted is not None:
        namespace = normalize_namespace(wanted)
        if namespace not in cars:
            raise BagError(f'bag {str(path)!r} has no car in namespace {namespace!r}; '
                           f'its cars: {", ".join(cars) or "none"}')
        return namespace
    if len(cars) > 1:
        raise BagError(f'bag {str(path)!r} holds several cars ({", ".join(cars)}): choose '
                       'one with --namespace')
    if not cars:
        raise BagError(f'bag {str(path)!r} holds no output topic of a car (its topics '
                       f'should end in {", ".join(OUTPUT_TOPIC_NAMES[:5])})')
    return cars[0]


def read_run(path: Path, params_files: Sequence[Path] = (),
             overrides: Sequence[str] = (), namespace: Optional[str] = None) -> RecordedRun:
    """Read one car of a bag into samples.  Parameters: those the recorder stored in
    the bag (schema defaults for a bag of ``ros2 bag record``), then
    ``params_files`` and ``overrides`` on top.  ``namespace`` picks the car
    (:func:`choose_namespace`)."""
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    if not path.is_dir():
        raise BagError(f'bag {str(path)!r} does not exist (a bag is a directory)')
    metadata = path / 'metadata.yaml'
    if not metadata.exists():
        raise BagError(f'bag {str(path)!r} has no metadata.yaml: the recorder was killed '
                       'before it closed the bag, so it cannot be read; record it again')
    try:
        reader = Reader(path)
        reader.open()
    except ReaderError as error:
        raise BagError(f'bag {str(path)!r} cannot be read: {error}') from None
    typestore = get_typestore(Stores.ROS2_JAZZY)
    information = yaml.safe_load(metadata.read_text())['rosbag2_bagfile_information']
    stored = (information.get('custom_data') or {}).get(PARAMS_KEY)
    values = dict(yaml.safe_load(stored)) if stored else {}
    for file in params_files:
        values.update(load_yaml(file))
    values.update(parse_override(text) for text in overrides)
    config = RunConfig.from_values(values)
    topics = output_topic_names(config)
    counts: Counter[str] = Counter()
    pending: dict[int, dict] = {}
    rows: list[tuple[int, list[float]]] = []
    try:
        car = choose_namespace([split_topic(c.topic)[0] for c in reader.connections
                                if split_topic(c.topic)[0]], namespace, path)
        for connection, _, raw in reader.messages():
            where, topic = split_topic(connection.topic)
            counts[topic] += 1
            if where != car or topic not in topics:
                continue
            message = typestore.deserialize_cdr(raw, connection.msgtype)
            stamp = stamp_of(message.header.stamp)
            parts = pending.setdefault(stamp, {})
            parts[topic] = message
            if len(parts) == len(topics):
                rows.append((stamp, sample_values(pending.pop(stamp))))
    finally:
        reader.close()
    if not rows:
        raise BagError(f'bag {str(path)!r} holds no complete output sample (topics: '
                       f'{dict(counts)}); record {", ".join(topics)}')
    rows.sort(key=lambda row: row[0])
    stamps = np.array([r[0] for r in rows], dtype=np.int64)
    values = np.array([r[1] for r in rows]).reshape(-1, len(SAMPLE_FIELDS))
    return RecordedRun(config, samples_from_table(stamps, values, config), stamps, values,
                       dict(counts))
