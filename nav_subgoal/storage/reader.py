"""
Reading rosbag2 bags: a directory with metadata.yaml, or a single .mcap file, from any writer.

The reader is rosbags (pure Python, no ROS install needed); message payloads are CDR and are
decoded with the ROS 2 Jazzy type store, or with the definitions embedded in the bag for
types that store does not know. Every problem is a :class:`BagError` (a ValueError) whose
message starts with the file and says what is wrong, so a command line can print it as one
line: a missing path, a truncated or corrupt file, a bag with no sensor_msgs/msg/LaserScan
topic, a message that does not decode.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import yaml


LASER_SCAN = 'sensor_msgs/msg/LaserScan'
ODOMETRY = 'nav_msgs/msg/Odometry'
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'

try:
    from yaml import CSafeLoader as _Loader
except ImportError:  # pragma: no cover - PyYAML built without libyaml
    from yaml import SafeLoader as _Loader


class BagError(ValueError):
    """A bag that cannot be read or used; the message names the file and the problem."""

    def __init__(self, path: Path | str, problem: str):
        super().__init__(f'{path}: {problem}')
        self.path = Path(path)
        self.problem = problem


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: name, message type, message count and recorded QoS profiles."""

    name: str
    msgtype: str
    count: int
    qos: tuple = ()
    msgdef: str = ''
    msgdef_format: str = 'ros2msg'
    digest: str = ''


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: topic, type, log (receive) time and its CDR payload."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes
    index: int = 0          # position of the message within its topic, from 0


_typestore = None


def typestore():
    """Return the shared ROS 2 Jazzy type store of rosbags."""
    global _typestore
    if _typestore is None:
        from rosbags.typesys import Stores, get_typestore
        _typestore = get_typestore(Stores.ROS2_JAZZY)
    return _typestore


def _friendly(error: BaseException) -> str:
    """Return an exception as a short clause: its message, else its type's name."""
    text = str(error).strip().rstrip('.')
    if not text or isinstance(error, MemoryError):
        return f'{type(error).__name__}{": " + text if text else ""}'
    return text[0].lower() + text[1:] if text[:1].isupper() and text[1:2].islower() else text


def _directory_metadata(path: Path) -> dict | None:
    """Return the rosbag2_bagfile_information of a bag directory's metadata.yaml, else None.

    None when it does not parse: rosbags then reports what is wrong with it.
    """
    try:
        info = yaml.load((path / 'metadata.yaml').read_text(), Loader=_Loader)
        info = info['rosbag2_bagfile_information']
        return info if isinstance(info, dict) else None
    except Exception:  # noqa: BLE001 - let rosbags report what is wrong with it
        return None


def _single_mcap(path: Path, info: dict | None) -> Path | None:
    """Return the .mcap of a one-file, uncompressed MCAP bag directory, else None.

    Such a bag is read through its .mcap directly (the summary holds everything), which skips
    rosbags' slow YAML parse of metadata.yaml; anything else goes to rosbags' directory reader.
    """
    try:
        files = info['relative_file_paths']
        if info.get('storage_identifier') != 'mcap' or len(files) != 1 or \
                str(info.get('compression_mode') or 'none').lower() not in ('', 'none') or \
                int(info.get('version', 0)) > 9:
            return None
        mcap = path / Path(files[0]).name
        return mcap if mcap.is_file() else None
    except Exception:  # noqa: BLE001 - let rosbags report what is wrong with it
        return None


def _resolve(path: Path) -> Path:
    """Return what rosbags should open: the bag directory, or the one .mcap file to read."""
    if not path.exists():
        raise BagError(path, 'no such file or directory')
    if path.is_dir():
        if (path / 'metadata.yaml').exists():
            return path
        files = sorted(path.glob('*.mcap'))
        if len(files) == 1:      # a bag directory that lost its metadata.yaml
            return files[0]
        if not files:
            raise BagError(path, 'not a rosbag2 bag: no metadata.yaml and no .mcap file in it')
        raise BagError(path, f'no metadata.yaml and {len(files)} .mcap files: give one of '
                             f'them ({", ".join(f.name for f in files[:3])})')
    if path.suffix != '.mcap':
        raise BagError(path, f"not a bag: expected a rosbag2 directory or a .mcap file, got "
                             f"a '{path.suffix or 'plain'}' file")
    return path


def _describe_open_error(path: Path, error: BaseException) -> str:
    """Turn a rosbags open error into the problem of a BagError."""
    text = _friendly(error)
    size = path.stat().st_size if path.is_file() else None
    if size == 0 or 'seems to be empty' in text:
        return 'the file is empty'
    if 'end magic' in text or 'footer' in text or 'summary offset' in text:
        return ('truncated MCAP file: its end (footer and index) is missing, so the recording '
                'was cut off or the copy is incomplete (`mcap recover` may rescue it)')
    if 'file magic' in text or 'unexpected record' in text.lower():
        return 'corrupt file: it does not start like an MCAP file'
    if 'profile' in text.lower():
        return f'not a ROS 2 MCAP file ({text})'
    return f'corrupt or unreadable bag ({text})'


class Bag:
    """An open bag; use as a context manager or call close()."""

    def __init__(self, path: Path | str):
        from rosbags.rosbag2 import Reader
        self.path = Path(path)
        target = _resolve(self.path)
        self._dir_meta = _directory_metadata(target) if target.is_dir() else None
        if self._dir_meta is not None:
            target = _single_mcap(target, self._dir_meta) or target
        self._target = target
        try:
            self._reader = Reader(target)
            self._reader.open()
        except BagError:
            raise
        except Exception as error:  # noqa: BLE001 - rosbags raises many kinds on bad files
            problem_path = target if target.is_file() else self.path
            raise BagError(self.path, _describe_open_error(problem_path, error)) from None
        self._connections = {}
        topics: dict[str, TopicInfo] = {}
        digests = self._metadata_digests()
        for c in self._reader.connections:
            if c.topic in topics and topics[c.topic].msgtype != c.msgtype:
                raise BagError(self.path, f"topic '{c.topic}' has two types "
                                          f'({topics[c.topic].msgtype}, {c.msgtype})')
            qos = tuple(getattr(c.ext, 'offered_qos_profiles', ()) or ())
            fmt = 'ros2idl' if c.msgdef.format.name == 'IDL' else 'ros2msg'
            old = topics.get(c.topic)
            topics[c.topic] = TopicInfo(c.topic, c.msgtype, (old.count if old else 0)
                                        + int(c.msgcount), qos or (old.qos if old else ()),
                                        c.msgdef.data or (old.msgdef if old else ''), fmt,
                                        c.digest or digests.get(c.topic, ''))
            self._connections.setdefault(c.topic, []).append(c)
        self.topics = topics
        self._registered: set[str] = set()

    # -- metadata --------------------------------------------------------------------------
    def _metadata_digests(self) -> dict[str, str]:
        """Return each topic's type_description_hash from metadata.yaml (none for a .mcap)."""
        out = {}
        for item in (self._dir_meta or {}).get('topics_with_message_count') or ():
            try:
                meta = item['topic_metadata']
                out[str(meta['name'])] = str(meta.get('type_description_hash') or '')
            except (KeyError, TypeError):
                continue
        return out

    @property
    def start_ns(self) -> int:
        """Return the log time of the first message (ns), 0 for an empty bag."""
        return int(self._reader.start_time) if self.message_count else 0

    @property
    def end_ns(self) -> int:
        """Return the log time of the last message (ns)."""
        return int(self._reader.end_time) - 1 if self.message_count else 0

    @property
    def duration_s(self) -> float:
        """Return the time from the first message to the last, s."""
        return max(0, self.end_ns - self.start_ns) * 1e-9

    @property
    def message_count(self) -> int:
        """Return the number of messages in the bag."""
        return int(self._reader.message_count)

    @property
    def custom_data(self) -> dict:
        """Return the metadata's custom_data (for a single .mcap: its rosbag2 metadata record)."""
        if self._dir_meta is not None:
            return dict(self._dir_meta.get('custom_data') or {})
        return dict(self._mcap_metadata().get('custom_data') or {})

    @property
    def ros_distro(self) -> str:
        """Return the ROS distribution the bag says it was recorded with, or ''."""
        if self._dir_meta is not None:
            return str(self._dir_meta.get('ros_distro') or '')
        distro = str(self._reader.ros_distro or '')
        if not distro and self._target.is_file():
            distro = str(self._mcap_metadata().get('ros_distro') or '')
        return distro

    def _mcap_metadata(self) -> dict:
        """Return the rosbag2 metadata that ros2 bag record (and rosbags) put in the .mcap."""
        if not hasattr(self, '_mcap_meta'):
            self._mcap_meta = {}
            try:
                from mcap.reader import make_reader
                with open(self._target, 'rb') as f:
                    for record in make_reader(f).iter_metadata():
                        if record.name == 'rosbag2':
                            text = record.metadata.get('serialized_metadata', '')
                            loaded = yaml.load(text, Loader=_Loader) or {}
                            self._mcap_meta = loaded.get('rosbag2_bagfile_information',
                                                         loaded)
            except Exception:  # noqa: BLE001 - optional information; the bag itself is fine
                self._mcap_meta = {}
        return self._mcap_meta

    def topics_of_type(self, msgtype: str) -> list[str]:
        """Return the topics with the given message type, sorted by name."""
        return sorted(t.name for t in self.topics.values() if t.msgtype == msgtype)

    def scan_topic(self, preferred: str | None = '/scan') -> str:
        """
        Return the LaserScan topic to use.

        ``preferred`` when the bag has it; else the only LaserScan topic. Raises BagError when
        the bag has none, when ``preferred`` is missing and there are several, or when
        ``preferred`` has another type.
        """
        scans = self.topics_of_type(LASER_SCAN)
        if preferred in self.topics:
            if self.topics[preferred].msgtype != LASER_SCAN:
                raise BagError(self.path, f"topic '{preferred}' is a "
                                          f'{self.topics[preferred].msgtype}, not a {LASER_SCAN}')
            return preferred
        if not scans:
            present = ', '.join(f'{t.name} ({t.msgtype})' for t in self.topics.values())
            raise BagError(self.path, f'no {LASER_SCAN} topic in the bag (topics: '
                                      f'{present or "none"})')
        if len(scans) == 1:
            return scans[0]
        raise BagError(self.path, f"no topic '{preferred}'; the bag has several LaserScan "
                                  f'topics ({", ".join(scans)}): choose one with --scan-topic')

    def describe(self) -> str:
        """Return a ``ros2 bag info``-like text: files, duration, messages per topic."""
        lines = [f'Bag:        {self.path}',
                 f'Storage:    {"rosbag2 directory" if self.path.is_dir() else "mcap file"}'
                 f' ({self.ros_distro or "distro unknown"})',
                 f'Duration:   {self.duration_s:.3f} s',
                 f'Start:      {self.start_ns * 1e-9:.3f} s',
                 f'Messages:   {self.message_count}',
                 'Topics:']
        width = max([len(t) for t in self.topics] + [5])
        for t in sorted(self.topics.values(), key=lambda t: t.name):
            lines.append(f'  {t.name:<{width}}  {t.msgtype:<34} {t.count:>7} msgs')
        return '\n'.join(lines)

    # -- messages --------------------------------------------------------------------------
    def messages(self, topics: Sequence[str] | None = None) -> Iterator[BagMessage]:
        """
        Yield the messages of ``topics`` (all when None) in log-time order.

        Messages with the same log time come in the order of ``topics`` (so that, say, an
        odometry message recorded at the same instant as a scan comes first). A read error
        part-way (a corrupt chunk) raises BagError.
        """
        wanted = list(self.topics) if topics is None else [t for t in topics if t in self.topics]
        rank = {t: i for i, t in enumerate(wanted)}
        conns = [c for t in wanted for c in self._connections.get(t, [])]
        if not conns:
            return
        counts = dict.fromkeys(wanted, 0)
        group: list[BagMessage] = []
        try:
            for conn, stamp, data in self._reader.messages(connections=conns):
                if group and stamp != group[0].log_time_ns:
                    group.sort(key=lambda m: rank[m.topic])
                    yield from group
                    group = []
                i = counts[conn.topic]
                counts[conn.topic] = i + 1
                group.append(BagMessage(conn.topic, conn.msgtype, int(stamp), data, i))
        except BagError:
            raise
        except Exception as error:  # noqa: BLE001 - corrupt chunks raise many kinds
            raise BagError(self.path, f'corrupt bag: reading failed after '
                                      f'{sum(counts.values())} messages '
                                      f'({_friendly(error)})') from None
        group.sort(key=lambda m: rank[m.topic])
        yield from group

    def _ensure_type(self, msgtype: str) -> None:
        """Register a type from the bag's embedded definition when the store lacks it."""
        store = typestore()
        if msgtype in store.types or msgtype in self._registered:
            return
        from rosbags.typesys import get_types_from_idl, get_types_from_msg
        info = next((t for t in self.topics.values() if t.msgtype == msgtype and t.msgdef),
                    None)
        if info is None:
            raise BagError(self.path, f'{msgtype}: unknown type and no definition in the bag')
        try:
            types = (get_types_from_idl(info.msgdef) if info.msgdef_format == 'ros2idl'
                     else get_types_from_msg(info.msgdef, msgtype))
            store.register(types)
        except Exception as error:  # noqa: BLE001
            raise BagError(self.path, f'{msgtype}: bad embedded definition '
                                      f'({_friendly(error)})') from None
        self._registered.add(msgtype)

    def decode(self, message: BagMessage):
        """
        Return the decoded message (a rosbags dataclass); BagError when it does not decode.

        rosbags' ``deserialize_cdr`` reads either byte order; a 1080-beam LaserScan takes about
        5 us, as fast as a hand-made decoder (benchmarks/bench_codecs.py).
        """
        try:
            self._ensure_type(message.msgtype)
            return typestore().deserialize_cdr(message.data, message.msgtype)
        except BagError:
            raise
        except Exception as error:  # noqa: BLE001 - broken payloads raise many kinds
            raise BagError(self.path, f"message {message.index} on '{message.topic}' "
                                      f'(t = {message.log_time_ns * 1e-9:.3f} s) does not decode '
                                      f'as {message.msgtype} ({_friendly(error)})') from None

    # -- life cycle ------------------------------------------------------------------------
    def close(self) -> None:
        """Close the files."""
        reader, self._reader = getattr(self, '_reader', None), None
        if reader is not None and reader.is_open:
            reader.close()

    def __enter__(self) -> 'Bag':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_bag(path: Path | str) -> Bag:
    """Open a rosbag2 directory or a single .mcap file; raise BagError naming the problem."""
    return Bag(path)


def read_messages(path: Path | str, topics: Iterable[str] | None = None,
                  decode: bool = True) -> list[tuple[str, int, object]]:
    """Return (topic, log_time_ns, message) of every message of ``topics`` (tests, tools)."""
    with open_bag(path) as bag:
        out = []
        for m in bag.messages(None if topics is None else list(topics)):
            out.append((m.topic, m.log_time_ns, bag.decode(m) if decode else m.data))
        return out
