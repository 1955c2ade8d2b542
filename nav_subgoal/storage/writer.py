"""
Writing rosbag2 bags as ``ros2 bag record -s mcap`` does: CDR bytes in, a bag directory out.

Only public APIs: the .mcap is written by the mcap package's ``Writer``, the message
definitions and their RIHS01 hashes come from rosbags' Jazzy type store (``generate_msgdef``,
``hash_rihs01``) or from the bag a topic is copied from, and metadata.yaml is written with
PyYAML. On disk, for a bag ``NAME``:

- ``NAME/metadata.yaml``: rosbag2 metadata version 9 (each topic's type, serialization
  format, offered QoS profiles and type description hash; message counts, start and
  duration; ``custom_data``; ``ros_distro: jazzy``), as ``ros2 bag info`` reads it;
- ``NAME/NAME_0.mcap``: profile ``ros2``; one schema per message type (encoding ``ros2msg``:
  the definition with its dependencies, as rosbag2_storage_mcap embeds it); one channel per
  topic (encoding ``cdr``, metadata ``offered_qos_profiles`` and ``topic_type_hash``);
  chunks (zstd, lz4 or uncompressed: every MCAP reader reads all three) with message
  indexes; the summary; and the ``rosbag2`` metadata record, so that a single .mcap copied
  out of the bag keeps its custom_data.

The bag is written into a hidden sibling directory ``.NAME.partial-PID`` and renamed into
place only when complete, so an interrupted run never leaves a bag that looks whole.
"""
from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import shutil
from typing import Sequence

import yaml

from nav_subgoal import __version__
from nav_subgoal.storage.reader import BagError, typestore

try:
    from yaml import CSafeDumper as _Dumper
except ImportError:  # pragma: no cover - PyYAML built without libyaml
    from yaml import SafeDumper as _Dumper

#: Offered QoS by kind: sensor data (best effort), reliable, and latched (transient local).
QOS_KINDS = ('sensor', 'reliable', 'latched')
#: Chunk compression: zstd (smaller), lz4 (about 5x faster to write, files ~40% larger), none.
COMPRESSIONS = ('zstd', 'lz4', 'none')
#: The ROS distribution whose message definitions the type store holds.
ROS_DISTRO = 'jazzy'
METADATA_VERSION = 9
_IDL_MARK = '=' * 80 + '\nIDL: '    # how an IDL definition starts in rosbag2 and rosbags


def qos_profile(kind: str):
    """Return the rosbags ``Qos`` offered by a publisher of this kind (see QOS_KINDS)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    if kind not in QOS_KINDS:
        raise ValueError(f'qos: must be one of {", ".join(QOS_KINDS)}, got {kind!r}')
    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, 5 if kind == 'sensor' else (1 if kind == 'latched' else 10),
               QosReliability.BEST_EFFORT if kind == 'sensor' else QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if kind == 'latched' else QosDurability.VOLATILE,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)


def qos_metadata(profiles: Sequence) -> list[dict]:
    """Return rosbags ``Qos`` profiles as rosbag2 metadata version 9 writes them."""
    def duration(t) -> dict:
        return {'sec': int(t.sec), 'nsec': int(t.nsec)}
    return [{'history': q.history.name.lower(), 'depth': int(q.depth),
             'reliability': q.reliability.name.lower(),
             'durability': q.durability.name.lower(), 'deadline': duration(q.deadline),
             'lifespan': duration(q.lifespan), 'liveliness': q.liveliness.name.lower(),
             'liveliness_lease_duration': duration(q.liveliness_lease_duration),
             'avoid_ros_namespace_conventions': bool(q.avoid_ros_namespace_conventions)}
            for q in profiles]


def _dump(data) -> str:
    return yaml.dump(data, Dumper=_Dumper, default_flow_style=False, sort_keys=True)


class CloseOrAbort:
    """As a context manager: close() on success, abort() on an exception."""

    def close(self):  # pragma: no cover - overridden
        raise NotImplementedError

    def abort(self):  # pragma: no cover - overridden
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


@dataclass
class _Topic:
    channel_id: int
    msgtype: str
    qos: list
    digest: str


class BagWriter(CloseOrAbort):
    """
    Write a rosbag2 MCAP bag at ``path`` (a directory), atomically.

    ``add_topic`` first, then ``write`` (CDR bytes), then ``close()`` renames the finished bag
    into place and returns its path. On an exception inside ``with BagWriter(...)``, or on
    ``abort()``, nothing is left at ``path``. ``compression`` (one of COMPRESSIONS) is the
    chunk compression inside the .mcap, which ROS tools, the mcap tools and rosbags read
    transparently.
    """

    def __init__(self, path: Path | str, *, overwrite: bool = False, compression: str = 'zstd',
                 custom_data: dict[str, str] | None = None):
        from mcap.writer import CompressionType, Writer
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression: must be one of {", ".join(COMPRESSIONS)}, got '
                             f'{compression!r}')
        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise BagError(self.path, 'exists already; not overwriting (remove it or choose '
                                      'another output)')
        if self.path.exists() and not self.path.is_dir():
            raise BagError(self.path, 'exists and is not a bag directory; not overwriting')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.parent / f'.{self.path.name}.partial-{os.getpid()}'
        if self._tmp.exists():
            shutil.rmtree(self._tmp)
        self._tmp.mkdir()
        self.file_name = f'{self.path.name}_0.mcap'       # as ros2 bag record names it
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._file = open(self._tmp / self.file_name, 'wb')
        self._mcap = Writer(self._file, compression=CompressionType[compression.upper()])
        self._mcap.start(profile='ros2', library=f'nav_subgoal {__version__} (mcap-python)')
        self._topics: dict[str, _Topic] = {}
        self._channel: dict[str, int] = {}
        self._schemas: dict[tuple[str, str], int] = {}
        self.counts: dict[str, int] = {}
        self._first_ns: int | None = None
        self._last_ns = 0
        self.closed = False

    def add_topic(self, topic: str, msgtype: str, *, qos: str | None = None,
                  msgdef: str | None = None, digest: str | None = None,
                  offered_qos: Sequence = ()) -> None:
        """
        Add a topic; its definition and type hash come from the Jazzy type store unless given.

        ``qos`` is one of 'sensor', 'reliable', 'latched' (default reliable); ``offered_qos``
        (rosbags Qos values, e.g. copied from another bag) wins over it. ``msgdef`` (with
        ``digest``, its RIHS01 hash, when known) is the definition a copied topic's payloads
        follow. Adding a topic again with the same type does nothing.
        """
        if topic in self._topics:
            if self._topics[topic].msgtype != msgtype:
                raise ValueError(f"topic '{topic}' is a {self._topics[topic].msgtype}, "
                                 f'not a {msgtype}')
            return
        store = typestore()
        if not msgdef:
            if msgtype not in store.types:
                raise ValueError(f'{msgtype}: not a Jazzy message type, and no definition '
                                 'given')
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            digest = store.hash_rihs01(msgtype)
        elif not digest and msgtype in store.types and \
                msgdef == store.generate_msgdef(msgtype, ros_version=2)[0]:
            digest = store.hash_rihs01(msgtype)
        key = (msgtype, msgdef)
        if key not in self._schemas:
            encoding = 'ros2idl' if msgdef.startswith(_IDL_MARK) else 'ros2msg'
            self._schemas[key] = self._mcap.register_schema(msgtype, encoding,
                                                            msgdef.encode('utf-8'))
        profiles = list(offered_qos) or [qos_profile(qos or 'reliable')]
        metadata = {'offered_qos_profiles': _dump(qos_metadata(profiles)).strip()}
        if digest:
            metadata['topic_type_hash'] = digest
        channel = self._mcap.register_channel(topic, 'cdr', self._schemas[key], metadata)
        self._topics[topic] = _Topic(channel, msgtype, profiles, digest or '')
        self._channel[topic] = channel
        self.counts[topic] = 0

    def write(self, topic: str, log_time_ns: int, data: bytes | memoryview) -> None:
        """Write one CDR payload on an added topic at a log time (ns)."""
        t = int(log_time_ns)
        self._mcap.add_message(self._channel[topic], t, data, t)
        self.counts[topic] += 1
        if self._first_ns is None or t < self._first_ns:
            self._first_ns = t
        if t > self._last_ns:
            self._last_ns = t

    def metadata(self) -> dict:
        """Return the rosbag2 metadata (the ``rosbag2_bagfile_information`` mapping) so far."""
        start = self._first_ns or 0
        duration = max(0, self._last_ns - start) if self._first_ns is not None else 0
        count = sum(self.counts.values())
        return {
            'version': METADATA_VERSION, 'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': name, 'type': t.msgtype,
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': qos_metadata(t.qos),
                                    'type_description_hash': t.digest},
                 'message_count': self.counts[name]} for name, t in self._topics.items()],
            'compression_format': '', 'compression_mode': '',
            'relative_file_paths': [self.file_name],
            'files': [{'path': self.file_name,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': dict(self.custom_data) or None,
            'ros_distro': ROS_DISTRO,
        }

    def close(self) -> Path:
        """Finish the bag and move it into place; return its path."""
        if self.closed:
            return self.path
        info = self.metadata()
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': _dump(info).strip()})
        self._mcap.finish()
        self._file.close()
        meta = self._tmp / 'metadata.yaml'
        meta.write_text(_dump({'rosbag2_bagfile_information': info}))
        if self.path.exists():
            shutil.rmtree(self.path)
        self._tmp.rename(self.path)
        self.closed = True
        return self.path

    def abort(self) -> None:
        """Drop everything written so far; nothing is left at the destination."""
        if self.closed:
            return
        self.closed = True
        try:
            self._file.close()
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)
