"""
Writing rosbag2 bags as ``ros2 bag record -s mcap`` would (no rclpy: CDR bytes in).

A bag is a directory with metadata.yaml and one .mcap file, with the Jazzy message
definitions (and their RIHS01 hashes) embedded and the offered QoS of every topic recorded.

Output is written into a hidden sibling directory (``.NAME.partial-PID``) and renamed into place
only when complete, so an interrupted run never leaves a bag that looks whole.
"""
from __future__ import annotations

import os
from pathlib import Path
import shutil
import struct
from typing import Sequence

from nav_subgoal.storage.reader import BagError, typestore

#: Offered QoS by kind: sensor data (best effort), reliable, and latched (transient local).
QOS_KINDS = ('sensor', 'reliable', 'latched')


def _qos(kind: str):
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    if kind not in QOS_KINDS:
        raise ValueError(f'qos: must be one of {", ".join(QOS_KINDS)}, got {kind!r}')
    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, 5 if kind == 'sensor' else (1 if kind == 'latched' else 10),
               QosReliability.BEST_EFFORT if kind == 'sensor' else QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if kind == 'latched' else QosDurability.VOLATILE,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)


_MESSAGE_HEAD = struct.Struct('<BQHIQQ')   # MCAP Message record: op, length, channel, seq, times


def _writer_class():
    """Return a rosbags Writer whose MCAP storage writes message records faster.

    rosbags 0.11's McapWriter builds every message record through a BytesIO and five calls;
    this one packs the record head in one struct call, and compresses chunks with zstd level
    1 (zstd_fast, as rosbag2's preset) in a background thread while the next chunk fills.
    The file is the same format.
    """
    global _FAST_WRITER
    if _FAST_WRITER is not None:
        return _FAST_WRITER
    from collections import defaultdict
    from io import BytesIO

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.storage_mcap import McapWriter
    try:
        from compression import zstd
    except ImportError:
        from backports import zstd

    class FastMcapWriter(McapWriter):
        def __init__(self, path, compression):
            super().__init__(path, compression)
            self._pool = None
            self._pending = None
            if self.compression == 'zstd':
                from concurrent.futures import ThreadPoolExecutor
                self._pool = ThreadPoolExecutor(1, thread_name_prefix='mcap_zstd')

        def close_chunk(self) -> None:
            """Compress the chunk in a thread (zstd frees the GIL); write the previous one."""
            if self._pool is None:
                super().close_chunk()
                return
            done = self.chunk
            future = self._pool.submit(zstd.compress, done.bio.getvalue(), level=1)
            self.chunk = type(done)(2**63 - 1, 0, BytesIO(), defaultdict(list))
            self._write_pending()
            self._pending = (done, future)

        def _write_pending(self) -> None:
            if self._pending is None:
                return
            (done, future), self._pending = self._pending, None
            compressed = future.result()
            current, self.chunk = self.chunk, done
            self.compressor = lambda _data: compressed
            try:
                super().close_chunk()        # rosbags writes the chunk and its indexes
            finally:
                self.chunk = current

        def close(self, version: int, metadata: str) -> None:
            # The metadata record inside the .mcap names the distro, as ros2 bag record does.
            metadata = metadata.replace('ros_distro: rosbags', 'ros_distro: jazzy')
            if self._pool is not None:
                if self.chunk.bio.tell():
                    self.close_chunk()
                self._write_pending()
                self._pool.shutdown()
            super().close(version, metadata)

        def abort(self) -> None:
            if self._pool is not None:
                self._pool.shutdown(cancel_futures=True)
            super().abort()

        def write(self, connection, timestamp: int, data) -> None:
            self.message_start_time = min(timestamp, self.message_start_time)
            self.message_end_time = max(timestamp, self.message_end_time)
            self.channel_stats[connection.id] += 1
            chunk = self.chunk
            chunk.message_start_time = min(timestamp, chunk.message_start_time)
            chunk.message_end_time = max(timestamp, chunk.message_end_time)
            bio = chunk.bio
            chunk.msgs[connection.id].append((timestamp, bio.tell()))
            bio.write(_MESSAGE_HEAD.pack(0x05, 22 + len(data), connection.id, 0, timestamp,
                                         timestamp))
            bio.write(data)
            if bio.tell() > 2**20:
                self.close_chunk()

    class FastWriter(Writer):
        """rosbags' Writer, with metadata.yaml written by PyYAML's C dumper, in one go."""

        STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: FastMcapWriter}
        final_file_name: str | None = None    # the .mcap's name once renamed (BagWriter)

        def close(self) -> None:
            import yaml

            from rosbags.rosbag2.metadata import dump_qos_v9
            if self.storage is None or self.compression_mode.name not in ('NONE', 'STORAGE'):
                super().close()
                return
            name = self.final_file_name or self.storage.path.name
            start = self.min_timestamp if self.counts and any(self.counts.values()) else 0
            duration = max(0, self.max_timestamp - self.min_timestamp) if start or \
                self.max_timestamp else 0
            count = sum(self.counts.values())
            info = {
                'version': self.version, 'storage_identifier': 'mcap',
                'duration': {'nanoseconds': duration},
                'starting_time': {'nanoseconds_since_epoch': start},
                'message_count': count,
                'topics_with_message_count': [
                    {'topic_metadata': {'name': c.topic, 'type': c.msgtype,
                                        'serialization_format': c.ext.serialization_format,
                                        'offered_qos_profiles':
                                            dump_qos_v9(c.ext.offered_qos_profiles),
                                        'type_description_hash': c.digest},
                     'message_count': self.counts[c.id]} for c in self.connections],
                'compression_format': '', 'compression_mode': '',
                'relative_file_paths': [name],
                'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                           'duration': {'nanoseconds': duration}, 'message_count': count}],
                'custom_data': self.custom_data or None,
                'ros_distro': 'jazzy',
            }
            dump = yaml.CSafeDumper if getattr(yaml, '__with_libyaml__', False) \
                else yaml.SafeDumper
            self.storage.close(self.version, yaml.dump(info, Dumper=dump).strip())
            self.storage = None
            tmp = self.metapath.with_suffix('.yaml.tmp')
            tmp.write_text(yaml.dump({'rosbag2_bagfile_information': info}, Dumper=dump))
            tmp.replace(self.metapath)

    _FAST_WRITER = FastWriter
    return FastWriter


_FAST_WRITER = None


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


class BagWriter(CloseOrAbort):
    """
    Write a rosbag2 MCAP bag at ``path`` (a directory), atomically.

    ``add_topic`` first, then ``write`` (CDR bytes), then
    ``close()`` renames the finished bag into place and returns its path. On an exception
    inside ``with BagWriter(...)``, or on ``abort()``, nothing is left at ``path``.
    ``compress`` uses zstd chunk compression inside the .mcap (as rosbag2's ``zstd_fast``
    storage preset does), which ROS tools and rosbags read transparently.
    """

    def __init__(self, path: Path | str, *, overwrite: bool = False, compress: bool = True,
                 custom_data: dict[str, str] | None = None):
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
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
        self._writer = _writer_class()(self._tmp, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, str(value))
        self._writer.open()
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.closed = False

    def add_topic(self, topic: str, msgtype: str, *, qos: str | None = None,
                  msgdef: str | None = None, digest: str | None = None,
                  offered_qos: Sequence = ()) -> None:
        """
        Add a topic; its definition comes from the Jazzy type store unless given.

        ``qos`` is one of 'sensor', 'reliable', 'latched' (default reliable);
        ``offered_qos`` (rosbags Qos values, e.g. copied from another bag) wins over it.
        """
        if topic in self._connections:
            return
        profiles = list(offered_qos) or [_qos(qos or 'reliable')]
        store = typestore()
        if not (msgdef and digest):
            msgdef, digest = None, None
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=store, msgdef=msgdef, rihs01=digest,
            offered_qos_profiles=profiles)
        self.counts[topic] = 0

    def write(self, topic: str, log_time_ns: int, data: bytes | memoryview) -> None:
        """Write one CDR payload on an added topic at a log time (ns)."""
        self._writer.write(self._connections[topic], int(log_time_ns), data)
        self.counts[topic] += 1

    def close(self) -> Path:
        """Finish the bag and move it into place; return its path."""
        if self.closed:
            return self.path
        final_name = f'{self.path.name}_0.mcap'
        self._writer.final_file_name = final_name
        self._writer.close()
        (self._tmp / f'{self._tmp.name}.mcap').rename(self._tmp / final_name)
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
            self._writer.abort()
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)
