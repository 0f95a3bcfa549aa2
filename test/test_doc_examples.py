# SPDX-License-Identifier: Apache-2.0
"""
Every command and transcript of the README and docs/ is run or compared here (issue 14).

Each fenced block of README.md and docs/*.md is preceded by a marker
``<!-- checked: test_file.py::test_name -->`` naming the test that runs it; the first test
below fails for a block without one or naming a test that does not exist, and the others
read their blocks from the pages themselves, so what a page says is what is run.
"""

import ast
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
MARKER = re.compile(r'^<!-- checked: (test_\w+\.py)::(test_\w+) -->$')
TRANSCRIPT_LINE = re.compile(r'^\[\s*\d+\.\d s\] (.*)$')
NUMBER = re.compile(r'-?\d+\.\d+|-?\d+')
EPISODE_TIME = re.compile(r'\d{8}T\d{6}')


def doc_blocks():
    """Return every fenced block of the pages: (page, line, language, text, marker)."""
    blocks = []
    for page in PAGES:
        lines = page.read_text().split('\n')
        index = 0
        while index < len(lines):
            if lines[index].startswith('```'):
                start = index
                language = lines[index][3:].strip()
                index += 1
                while not lines[index].startswith('```'):
                    index += 1
                marker = MARKER.match(lines[start - 1]) if start else None
                blocks.append((page, start + 1, language, '\n'.join(lines[start + 1:index]),
                               marker.groups() if marker else None))
            index += 1
    return blocks


def blocks_of(test_name):
    """Return the texts of the blocks whose marker names ``test_name``, in page order."""
    texts = [text for _, _, _, text, marker in doc_blocks()
             if marker == ('test_doc_examples.py', test_name)]
    assert texts, f'no block names {test_name}'
    return texts


def commands(block):
    """Return the shell commands of a bash block (continuation lines joined)."""
    joined = block.replace('\\\n', ' ')
    return [line for line in joined.split('\n') if line.strip() and not line.startswith('#')]


def environment(home):
    """Return an environment for running the pages' commands with ``home`` as ROS_HOME."""
    env = dict(os.environ, ROS_HOME=str(home / 'ros'), PYTHONUNBUFFERED='1')
    env['PATH'] = f'{pathlib.Path(sys.executable).parent}:{env.get("PATH", "")}'
    return env


def transcript(output):
    """Return the transcript lines (without their times) that an episode printed."""
    found = []
    for line in output.split('\n'):
        match = TRANSCRIPT_LINE.match(line.strip())
        if match:
            found.append(match.group(1))
    return found


def same_line(documented, printed, tolerance=0.031):
    """Tell whether two transcript lines say the same, their numbers within ``tolerance``."""
    # An episode id carries the time it began.
    documented, printed = (EPISODE_TIME.sub('<time>', line) for line in (documented, printed))
    if NUMBER.sub('#', documented) != NUMBER.sub('#', printed):
        return False
    pairs = zip(NUMBER.findall(documented), NUMBER.findall(printed))
    return all(abs(float(a) - float(b)) <= tolerance for a, b in pairs)


def assert_transcript_shows(block, printed, tolerance=0.031):
    """Check that the block's lines appear in the printed transcript, in their order."""
    documented = transcript(block)
    assert documented, block
    position = 0
    for line in documented:
        while position < len(printed) and not same_line(line, printed[position], tolerance):
            position += 1
        assert position < len(printed), f'{line!r} is not in the transcript:\n' + '\n'.join(
            printed)
        position += 1


def run_episode_command(command, cwd, home, timeout=300):
    """Run one documented ./scripts/run_episode.sh command from ``cwd``; return its output."""
    assert command.startswith('./scripts/run_episode.sh'), command
    script = str(ROOT / 'scripts' / 'run_episode.sh')
    line = script + command[len('./scripts/run_episode.sh'):]
    completed = subprocess.run(['bash', '-c', line], cwd=cwd, env=environment(home),
                               capture_output=True, text=True, timeout=timeout)
    assert completed.returncode == 0, completed.stdout[-4000:] + completed.stderr[-4000:]
    return completed.stdout


def run_lines(test_name, tmp_path, timeout):
    """Run each command of the test's (first) block in order from ``tmp_path``; return outputs."""
    outputs = []
    for line in commands(blocks_of(test_name)[0]):
        completed = subprocess.run(['bash', '-c', line], cwd=tmp_path,
                                   env=environment(tmp_path), capture_output=True, text=True,
                                   timeout=timeout)
        assert completed.returncode == 0, (line, completed.stdout[-3000:], completed.stderr)
        outputs.append(completed.stdout)
    return outputs


def test_every_block_is_checked_by_a_test_that_exists():
    """A block without a marker, or naming a missing test, would be free to go stale."""
    defined = {}
    for path in (ROOT / 'test').glob('test_*.py'):
        tree = ast.parse(path.read_text())
        defined[path.name] = {node.name for node in tree.body
                              if isinstance(node, ast.FunctionDef)}
    blocks = doc_blocks()
    assert len(blocks) >= 12
    for page, line, _, _, marker in blocks:
        where = f'{page.relative_to(ROOT)}:{line}'
        assert marker, f'{where}: no <!-- checked: test_file.py::test_name --> before it'
        assert marker[1] in defined.get(marker[0], ()), f'{where}: {marker} does not exist'
    named = {marker[1] for *_, marker in blocks if marker[0] == 'test_doc_examples.py'}
    here = {name for name in defined['test_doc_examples.py'] if name.startswith('test_')}
    assert named <= here


def test_every_link_between_the_pages_leads_somewhere():
    """Relative links of the pages name files that exist."""
    for page in PAGES:
        for target in re.findall(r'\]\(([^)#]+)(?:#[^)]*)?\)', page.read_text()):
            if '://' in target:
                continue
            assert (page.parent / target).exists(), f'{page.relative_to(ROOT)}: {target}'


def test_the_two_commands():
    """The README's second command is the one CI runs; the first is run below."""
    first, second = (line.split('#')[0].strip()
                     for line in commands(blocks_of('test_the_two_commands')[0]))
    assert first == blocks_of('test_the_default_episode')[0].strip()
    ci = (ROOT / '.ci' / 'run').read_text()
    assert re.search(rf'^{re.escape(second)}( |$)', ci, re.MULTILINE), ci
    assert 'exec python -m pytest test ' in (ROOT / 'scripts' / 'run_tests.sh').read_text()


def test_the_options_table_lists_every_option():
    """docs/running.md's table names every option of dressing_episode, and no other."""
    from baxter_dressing.tools.episode import build_parser
    options = {option for action in build_parser()._actions for option in action.option_strings
               if option.startswith('--') and option != '--help'}
    page = (ROOT / 'docs' / 'running.md').read_text()
    table = set(re.findall(r'^\| (`--[^|]*)\|', page, re.MULTILINE))
    documented = {name for cell in table for name in re.findall(r'`(--[\w-]+)', cell)}
    assert documented == options, (options - documented, documented - options)


@pytest.mark.ros
def test_the_default_episode(tmp_path):
    """./scripts/run_episode.sh as documented prints the documented transcript."""
    command, transcript_block = blocks_of('test_the_default_episode')
    printed = transcript(run_episode_command(command.strip(), tmp_path, tmp_path))
    # The nearest pose is found from where the person is seen: one grid cell either way.
    assert_transcript_shows(transcript_block, printed, tolerance=0.051)
    for name in ('report.json', 'final_scene.png', 'episode.png'):
        assert (tmp_path / 'output' / name).stat().st_size > 0, name
    assert list((tmp_path / 'output' / 'speech').glob('*.wav'))


@pytest.mark.ros
def test_learning_across_two_episodes(tmp_path):
    """The learning example: what the first run learns, the second run no longer asks."""
    block, first_transcript, second_transcript, stored = blocks_of(
        'test_learning_across_two_episodes')
    activate, build, first, second, show = commands(block)
    assert activate.split('#')[0].split() == ['source', '.venv/bin/activate']
    # The venv of this test run (its tools are on PATH in environment()).
    assert (pathlib.Path(sys.executable).parent / 'activate').exists()
    env = environment(tmp_path)
    subprocess.run(['bash', '-c', build], cwd=tmp_path, env=env, check=True, timeout=180,
                   capture_output=True)
    for command, documented in ((first, first_transcript), (second, second_transcript)):
        output = run_episode_command(command, tmp_path, tmp_path)
        # Both draw from the map built first: vision's view of the person, noise and all,
        # finds it (a map built again from that view can differ at its edge).
        assert re.search(r'reachability map +\d+ cells, cached', output), output[-3000:]
        printed = transcript(output)
        assert_transcript_shows(documented, printed)
    assert not any('closer' in line and 'Request 2' in line for line in printed), printed
    shown = subprocess.run(['bash', '-c', show], cwd=tmp_path, env=env, check=True,
                           timeout=60, capture_output=True, text=True).stdout.split('\n')
    shown = [line for line in shown if line.strip()]
    documented = [line for line in stored.split('\n') if line.strip()]
    assert len(shown) == len(documented) and all(
        same_line(a, b) for a, b in zip(documented, shown)), (documented, shown)


@pytest.mark.ros
def test_a_sharded_evaluation(tmp_path):
    """docs/evaluation.md's shards: two shares of two trials, then merged into one file."""
    outputs = run_lines('test_a_sharded_evaluation', tmp_path, timeout=400)
    from baxter_dressing.tools.evaluate import read_rows
    shards = [read_rows(tmp_path / 'sweep' / f'results-shard-{k}-of-2.csv') for k in (1, 2)]
    assert [[row['trial'] for row in shard] for shard in shards] == [[0], [1]]
    merged = read_rows(tmp_path / 'sweep' / 'results.csv')
    assert [row['trial'] for row in merged] == [0, 1]
    assert all(row['success'] and row['achieved_real_time_factor'] for row in merged)
    assert 'merged 2 episodes of 2 files' in outputs[2]


def test_the_ros2_control_controller_names_the_bridge_joints():
    """The contract's controller YAML commands the seven joints the bridge sends, in order."""
    import yaml
    from baxter_dressing.robot_model import RIGHT_ARM_JOINTS
    (text,) = blocks_of('test_the_ros2_control_controller_names_the_bridge_joints')
    parameters = yaml.safe_load(text)['joint_trajectory_controller']['ros__parameters']
    assert tuple(parameters['joints']) == RIGHT_ARM_JOINTS
    assert parameters['command_interfaces'] == ['position']  # the bridge sends positions
    bridge = (ROOT / 'baxter_dressing' / 'nodes' / 'ros2_control_bridge.py').read_text()
    assert 'JointTrajectory(joint_names=list(RIGHT_ARM_JOINTS))' in bridge


def test_dressing_kb(tmp_path):
    """Each dressing_kb line of docs/tools.md, in order, on a fresh knowledge base."""
    outputs = run_lines('test_dressing_kb', tmp_path, timeout=60)
    assert 'head.x > 0.900 m' in outputs[0] and 'alice' in outputs[1].split()
    assert 'head.x > 0.900 m' in outputs[2]
    assert (tmp_path / 'alice.json').exists()
    assert 'head.x > 0.900 m' in outputs[6]  # imported back after the delete
    assert 'deleted 1 constraint' in outputs[7]


@pytest.mark.ros
def test_dressing_reachability(tmp_path):
    """docs/tools.md's dressing_reachability lines build, rebuild, list and clear a map."""
    outputs = run_lines('test_dressing_reachability', tmp_path, timeout=180)
    cache = tmp_path / 'ros' / 'baxter_dressing' / 'reachability'
    assert 'cells feasible' in outputs[0] and 'cells feasible' in outputs[1], outputs
    assert 'reachability-' in outputs[2], outputs  # the list names the map
    assert not list(cache.glob('reachability-*.json'))  # cleared


@pytest.mark.ros
def test_dressing_record(tmp_path):
    """The documented dressing_record line records a published topic until SIGINT."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    line, = commands(blocks_of('test_dressing_record')[0])
    recorder = subprocess.Popen(['bash', '-c', f'exec {line}'], cwd=tmp_path,
                                env=environment(tmp_path), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
    publisher_code = textwrap.dedent("""
        import time
        import rclpy
        from std_msgs.msg import String
        rclpy.init()
        node = rclpy.create_node('doc_motion_source')
        publisher = node.create_publisher(String, '/user/motion', 10)
        end = time.monotonic() + 6.0
        while time.monotonic() < end:
            publisher.publish(String(data='stopped'))
            time.sleep(0.05)
        node.destroy_node()
        rclpy.try_shutdown()
    """)
    try:
        subprocess.run([sys.executable, '-c', publisher_code], env=environment(tmp_path),
                       timeout=60, check=True)
    finally:
        os.killpg(recorder.pid, signal.SIGINT)
        output, _ = recorder.communicate(timeout=30)
    assert recorder.returncode == 0, output
    with open(tmp_path / 'episode.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        motions = [message.data for _, channel, _, message in reader.iter_decoded_messages()
                   if channel.topic == '/user/motion']
    assert motions and set(motions) == {'stopped'}, output


def test_reading_a_recording(tmp_path):
    """The Python snippet of docs/tools.md reads a recording written by the package."""
    from baxter_dressing.recording import McapRecording
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    (tmp_path / 'output').mkdir()
    recording = McapRecording(tmp_path / 'output' / 'episode.mcap')
    recording.add_topic('/user/motion', 'std_msgs/msg/String')
    for index, state in enumerate(('lost', 'stopped', 'moving')):
        recording.write('/user/motion', serialize_message(String(data=state)), 1000 + index)
    recording.close()
    snippet = blocks_of('test_reading_a_recording')[0]
    completed = subprocess.run([sys.executable, '-c', snippet], cwd=tmp_path,
                               capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.split() == ['1000', 'lost', '1001', 'stopped', '1002', 'moving']


def test_the_layout_names_what_exists():
    """docs/design.md's layout: every file and folder it names is in the package."""
    layout = blocks_of('test_the_layout_names_what_exists')[0]
    folder = ROOT
    named = 0
    for line in layout.split('\n'):
        if not line.strip():
            continue
        first = line.split()[0].rstrip(',')
        if not line.startswith(' '):
            folder = ROOT / first if first.endswith('/') else ROOT
        for token in re.findall(r'[\w./-]+\.(?:py|yaml|rviz|urdf|xml|cfg|md)\b|[\w/]+/(?=\s|,|$)',
                                line):
            from_root = '/' in token.rstrip('/') or token.endswith('/') or folder == ROOT
            path = (ROOT if from_root else folder) / token
            assert path.exists(), f'{token} (from: {line.strip()})'
            named += 1
    assert named >= 40, named


def test_the_status_example_is_a_valid_record():
    """docs/driver_contract.md's trajectory status example is a record the executive takes."""
    from baxter_dressing.core.records import decode, TrajectoryStatusRecord
    example = blocks_of('test_the_status_example_is_a_valid_record')[0]
    record = decode(example, TrajectoryStatusRecord)
    assert record.status == 'succeeded' and record.trajectory_id == '12.000000005'


@pytest.mark.ros
@pytest.mark.skipif(shutil.which('colcon') is None and not (
    pathlib.Path(sys.executable).parent / 'colcon').exists(),
    reason='colcon is not installed (scripts/run_tests.sh installs it)')
def test_the_workspace_build(tmp_path):
    """docs/running.md's workspace lines: colcon build, source, pip, ros2 run constraint_kb."""
    block = blocks_of('test_the_workspace_build')[0]
    # ros2cli is not on PyPI: ros2 run is what it does, the installed executable.
    script = textwrap.dedent("""
        set -e
        ros2() {
          [ "$1" = run ] || { echo "only ros2 run is available here" >&2; return 2; }
          exec "$(colcon_prefix "$2")/lib/$2/$3" "${@:4}"
        }
        colcon_prefix() { local p; IFS=: read -ra p <<< "$AMENT_PREFIX_PATH";
          for d in "${p[@]}"; do [ -d "$d/lib/$1" ] && { echo "$d"; return; }; done; }
    """) + block + '\n'
    env = environment(tmp_path)
    env['HOME'] = str(tmp_path / 'home')
    (tmp_path / 'home').mkdir()
    env.pop('AMENT_PREFIX_PATH', None)
    process = subprocess.Popen(['bash', '-c', script], cwd=ROOT, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               start_new_session=True)
    lines = []
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            lines.append(line)
            if 'constraint knowledge base at' in line:
                break
        assert process.poll() is None, ''.join(lines[-60:])
        installed = (tmp_path / 'home' / 'ws' / 'install' / 'baxter_dressing' / 'lib'
                     / 'baxter_dressing' / 'constraint_kb')
        assert installed.exists()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGINT)
        rest, _ = process.communicate(timeout=30)
    assert process.returncode == 0, ''.join(lines[-40:]) + rest
    assert 'Traceback' not in ''.join(lines) + rest
