# SPDX-License-Identifier: Apache-2.0
"""MCAP recordings (baxter_dressing/recording.py) written and read back, without a graph."""

from baxter_dressing.recording import McapRecording, message_definition, qos_metadata
from geometry_msgs.msg import Pose, PoseArray
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray
import yaml


def test_a_definition_carries_every_type_it_uses():
    """PoseArray: its own text, then Header, Time, Pose, Point, Quaternion, once each."""
    text = message_definition('geometry_msgs/msg/PoseArray')
    own = text.split('=' * 80)[0]
    assert 'Pose[] poses' in own and 'std_msgs/Header header' in own
    used = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert sorted(used) == sorted(['std_msgs/Header', 'builtin_interfaces/Time',
                                   'geometry_msgs/Pose', 'geometry_msgs/Point',
                                   'geometry_msgs/Quaternion'])
    markers = message_definition('visualization_msgs/msg/MarkerArray')
    assert 'MSG: visualization_msgs/Marker' in markers
    assert 'MSG: builtin_interfaces/Duration' in markers


def test_an_unknown_type_is_named():
    """A type whose .msg is not installed raises, saying what was looked for."""
    with pytest.raises(LookupError, match='nosuch_msgs/msg/Thing.msg'):
        message_definition('nosuch_msgs/msg/Thing')


def test_messages_round_trip_through_the_file(tmp_path):
    """CDR bytes in, the same messages out; mcap_ros2 decodes them from the schemas."""
    path = tmp_path / 'episode.mcap'
    recording = McapRecording(path)
    poses = PoseArray(poses=[Pose()] * 15)
    poses.header.frame_id = 'kinect'
    poses.poses[0].position.x = 1.25
    recording.add_topic('/skeleton', 'geometry_msgs/msg/PoseArray', qos_metadata(2, 1, 5))
    recording.add_topic('/user/motion', 'std_msgs/msg/String')
    recording.add_topic('/sim/markers', 'visualization_msgs/msg/MarkerArray')
    assert not recording.add_topic('/skeleton', 'geometry_msgs/msg/PoseArray')
    for index in range(3):
        recording.write('/skeleton', serialize_message(poses), 1000 + index)
    recording.write('/user/motion', serialize_message(String(data='stopped')), 2000)
    recording.write('/sim/markers', serialize_message(MarkerArray()), 3000)
    recording.close()
    recording.close()
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary.statistics.message_count == 5
        topics = {channel.topic: channel for channel in summary.channels.values()}
        assert set(topics) == {'/skeleton', '/user/motion', '/sim/markers'}
        assert yaml.safe_load(topics['/skeleton'].metadata['offered_qos_profiles'])[0][
            'depth'] == 5
        assert {schema.encoding for schema in summary.schemas.values()} == {'ros2msg'}
        decoded = list(reader.iter_decoded_messages())
    skeletons = [m for _, channel, _, m in decoded if channel.topic == '/skeleton']
    assert len(skeletons) == 3 and skeletons[0].poses[0].position.x == 1.25
    assert skeletons[0].header.frame_id == 'kinect'
    with open(path, 'rb') as stream:
        raw = [(c.topic, m.data) for _, c, m in make_reader(stream).iter_messages()]
    motion = [data for topic, data in raw if topic == '/user/motion']
    assert deserialize_message(motion[0], String).data == 'stopped'


def test_an_existing_file_is_never_overwritten(tmp_path):
    """A recording is a new file: an existing one is refused."""
    path = tmp_path / 'episode.mcap'
    path.write_bytes(b'precious')
    with pytest.raises(FileExistsError):
        McapRecording(path)
    assert path.read_bytes() == b'precious'
