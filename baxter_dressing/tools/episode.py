# SPDX-License-Identifier: Apache-2.0
"""
dressing_episode: one simulated dressing episode, every node its own process.

Starts the nodes of config/bringup.yaml under simulated time, starts an episode, prints a
transcript (each request, what the person did, what was learned) and the report, writes a
PNG of the final scene and a PNG plot of the episode, stops every process it started and
exits 0 only if the episode succeeded.
"""

import argparse
import json
import os
import pathlib
import random
import signal
import socket
import subprocess
import sys
import time

from baxter_dressing.bringup_description import (
    DDS_PROFILE_VARIABLES, load_bridge, load_description, load_switches, node_overrides,
    simulation_dds_environment, switched_on)
from baxter_dressing.core.records import encode
from baxter_dressing.resources import config_path, named_config
from baxter_dressing.storage.private_files import (
    private_directory, PRIVATE_UMASK, write_private_file)

EXIT_SUCCESS, EXIT_FAILED, EXIT_ERROR = 0, 1, 2


def parameter_text(value):
    """Return a parameter value as --ros-args -p text."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


RESTARTS = 3  # a node that crashes during an episode is started again this many times
START_RETRY_SECONDS = 5.0  # the start service unanswered this long is called again


def simulation_environment(description):
    """
    Return the environment of a simulated episode's nodes, and give it to this process too.

    A simulated episode is a world of its own: its own domain (ROS_DOMAIN_ID when set, else
    a random one), this machine only, and quick discovery (config/fastdds_simulation.xml)
    unless a DDS profile is set.
    """
    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 100)))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.update(simulation_dds_environment(description.parent, env))
    os.environ.update({name: env[name] for name in (
        'ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', *DDS_PROFILE_VARIABLES)
        if name in env})
    return env


def start_nodes(nodes, overrides, log_dir, env, sim_time=True):
    """
    Start every node as ``python -m baxter_dressing.nodes.<name>``; return the processes.

    With ``sim_time`` every node but the clock source runs with use_sim_time. A node's
    output goes to ``<log_dir>/<name>.log``, appended to when it is started again.
    """
    processes = {}
    for node in nodes:
        args = [sys.executable, '-m', f'baxter_dressing.nodes.{node.name}', '--ros-args']
        for parameter_file in node.parameter_files:
            args += ['--params-file', str(parameter_file)]
        if sim_time and not node.clock_source:
            args += ['-p', 'use_sim_time:=true']
        for name, value in overrides.get(node.name, {}).items():
            args += ['-p', f'{name}:={parameter_text(value)}']
        log = open(log_dir / f'{node.name}.log', 'a')
        processes[node.name] = (subprocess.Popen(
            args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
            # nodes/common.py EXIT_WITH_PARENT: a node outlives no killed bringup.
            env=dict(env, PYTHONUNBUFFERED='1', BAXTER_DRESSING_EXIT_WITH_PARENT='1')), log)
    return processes


def stop_nodes(processes, timeout=5.0):
    """SIGINT every process group, then SIGKILL what is left."""
    for process, _ in processes.values():
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGINT)
    deadline = time.monotonic() + timeout
    for process, log in processes.values():
        try:
            process.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        log.close()


class MemorySampler:
    """
    Peak resident memory of every node process, sampled at most twice a second.

    It also keeps each process's CPU time (user and system) from the episode's start to
    its last sample: where an episode's time goes when it falls short of its real-time
    factor.
    """

    def __init__(self, processes):
        """Watch the processes of start_nodes (and this process, the observer)."""
        import psutil
        self.handles = {name: psutil.Process(process.pid)
                        for name, (process, _) in processes.items()}
        self.handles['dressing_episode'] = psutil.Process()
        self.peak = dict.fromkeys(self.handles, 0)
        self.total = 0
        self.last = 0.0
        self.cpu_first = {name: self._cpu(handle) for name, handle in self.handles.items()}
        self.cpu_last = dict(self.cpu_first)

    @staticmethod
    def _cpu(handle):
        try:
            times = handle.cpu_times()
        except Exception:  # the process ended: psutil raises its own errors
            return None
        return times.user + times.system + getattr(times, 'children_user', 0.0) + getattr(
            times, 'children_system', 0.0)

    def cpu_seconds(self):
        """Return {node: CPU seconds used since the start, 'all': their sum}."""
        used = {name: round(self.cpu_last[name] - self.cpu_first[name], 2)
                for name in self.handles
                if self.cpu_first[name] is not None and self.cpu_last[name] is not None}
        used['all'] = round(sum(used.values()), 2)
        return used

    def sample(self):
        """Record the current resident set sizes."""
        now = time.monotonic()
        if now - self.last < 0.5:
            return
        self.last = now
        total = 0
        for name, handle in self.handles.items():
            try:
                rss = handle.memory_info().rss
            except Exception:  # the process ended: psutil raises its own errors
                continue
            self.cpu_last[name] = self._cpu(handle) or self.cpu_last[name]
            self.peak[name] = max(self.peak[name], rss)
            total += rss
        self.total = max(self.total, total)

    def peaks(self):
        """Return {node: peak MB, 'all': peak MB of the sum}."""
        result = {name: round(value / 2 ** 20, 1) for name, value in self.peak.items()}
        result['all'] = round(self.total / 2 ** 20, 1)
        return result


class Supervisor:
    """Keeps the episode's nodes running: restarts a crashed node, ends on a start-up error."""

    def __init__(self, nodes, overrides, log_dir, env, sim_time, processes):
        """Watch ``processes`` (of start_nodes) of the NodeSpecs ``nodes``."""
        self.nodes = {node.name: node for node in nodes}
        self.overrides, self.log_dir, self.env = overrides, log_dir, env
        self.sim_time = sim_time
        self.processes = processes
        self.restarts = dict.fromkeys(self.nodes, 0)
        self.fatal = ''

    def check(self, say=print):
        """Restart nodes that crashed; set ``fatal`` when one cannot run (exit code 2)."""
        for name, (process, log) in list(self.processes.items()):
            code = process.poll()
            if code is None:
                continue
            log.close()
            if code == 2 or self.restarts[name] >= RESTARTS:
                self.fatal = (f'{name} exited with code {code}'
                              + ('' if code == 2 else f' after {RESTARTS} restarts')
                              + f'; see {self.log_dir / (name + ".log")}')
                del self.processes[name]
                return
            self.restarts[name] += 1
            say(f'dressing_episode: {name} exited with code {code}; starting it again '
                f'({self.restarts[name]}/{RESTARTS})')
            self.processes.update(start_nodes([self.nodes[name]], self.overrides,
                                              self.log_dir, self.env, self.sim_time))


def episode_started(response):
    """
    Return True when the executive's answer to a start call means the episode began.

    A call made again (the first one's answer lost) finds the episode the first began: the
    executive answers "already starting" or "busy: <state>". The nodes are this command's
    own, so nobody else began it.
    """
    if response is None:
        return False
    return bool(response.success or response.message == 'already starting'
                or response.message.startswith('busy:'))


class Observer:
    """An rclpy client that starts the episode and records what happens."""

    def __init__(self, verbose=True, sim_time=True):
        """Create the node (on simulated time unless told otherwise) and its subscriptions."""
        import rclpy
        from rclpy.parameter import Parameter
        from baxter_dressing.core.records import decode
        from baxter_dressing.nodes.common import (
            default_executor_class, LATCHED, RELIABLE, SENSOR)
        from baxter_dressing.nodes.conversions import pose_array_to_parts
        from geometry_msgs.msg import PoseArray
        from std_msgs.msg import String
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(
            'episode_observer', context=self.context,
            parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, sim_time)])
        # The nodes' executor (the EventsExecutor unless BAXTER_DRESSING_EXECUTOR says
        # otherwise): at a factor of 5 the standard one cost this observer, which receives
        # /clock and the body parts, about as much CPU as vision.
        self.executor = default_executor_class()(context=self.context)
        self.executor.add_node(self.node)
        self.transcript, self.requests, self.heads, self.verdicts = [], [], [], []
        self.report = None
        self.report_arrived = None  # wall clock (monotonic) of the report's arrival
        self.report_arrived_clock = None  # the ROS clock (simulated s) at its arrival
        self.constraints = []
        self.constraints_record = None
        self.torso = None  # the latest torso position seen by vision, in base
        self.feasible = []

        def on_report(message):
            self.report = decode(message.data)
            self.report_arrived = time.monotonic()
            self.report_arrived_clock = self.now()

        def on_parts(message):
            try:
                parts = pose_array_to_parts(message)
            except ValueError:
                return
            stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
            self.heads.append((stamp, *parts['head'].position))
            self.torso = parts['torso'].position

        def on_transcript(message):
            self.transcript.append((self.now(), message.data))
            if verbose:
                print(f'[{self.now():7.1f} s] {message.data}', flush=True)

        def on_request(message):
            self.requests.append((self.now(), decode(message.data)))

        def on_constraints(message):
            self.constraints_record = decode(message.data)
            self.constraints = self.constraints_record.constraints

        def on_map(message):
            self.feasible = decode(message.data).positions

        node = self.node
        node.create_subscription(String, 'dressing/episode', on_report, LATCHED)
        node.create_subscription(String, 'dressing/transcript', on_transcript, RELIABLE)
        node.create_subscription(String, 'user/request', on_request, RELIABLE)
        node.create_subscription(String, 'constraints', on_constraints, LATCHED)
        node.create_subscription(String, 'arm_planner/reachability', on_map, LATCHED)
        node.create_subscription(PoseArray, 'user/body_parts', on_parts, SENSOR)

    def episode_seen(self):
        """Return True once the executive has said an episode began or sent its report."""
        return self.report is not None or any(
            text.startswith('Episode ') for _, text in self.transcript)

    def now(self):
        """Return the simulated time in seconds."""
        return self.node.get_clock().now().nanoseconds * 1e-9

    def spin_until(self, predicate, timeout, every=None):
        """
        Spin until predicate() or ``timeout`` wall seconds; return predicate().

        ``every``, if given, is called between spins (e.g. to sample memory).
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not predicate():
            self.executor.spin_once(timeout_sec=0.05)
            if every is not None:
                every()
        return predicate()

    def call(self, service, timeout=30.0, alive=lambda: True, retry_every=None,
             seen=lambda: False):
        """
        Call a std_srvs/Trigger service; return the response or None.

        Waiting for the service stops early when ``alive()`` turns false. With
        ``retry_every`` (s), a call unanswered that long is made again, and the first answer
        to any of them is returned: Fast DDS can drop the answer to a call made just after
        discovery (the service's "failed to send response (timeout): client will not
        receive response", ros2/rmw_fastrtps#842), so the service must take a repeated
        call as the same one. ``seen()`` true ends the wait (and the retries) with None:
        what the call was for is seen to have happened another way.
        """
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, service)
        began = time.monotonic()
        self.spin_until(lambda: client.service_is_ready() or not alive(), timeout)
        if not client.service_is_ready():
            return None
        futures = []
        while True:
            futures.append(client.call_async(Trigger.Request()))
            left = timeout - (time.monotonic() - began)
            wait = left if retry_every is None else min(retry_every, left)
            self.spin_until(lambda: any(future.done() for future in futures) or seen(),
                            max(wait, 0.0))
            done = [future for future in futures if future.done()]
            if done:
                return done[0].result()
            if seen() or time.monotonic() - began >= timeout or not alive():
                return None
            print(f'dressing_episode: no answer from {service} in {retry_every:g} s; '
                  f'calling again', file=sys.stderr)

    def set_parameters(self, node, values, timeout=10.0):
        """
        Set ``values`` ({name: value}) on ``node`` at once (all or none); raise on refusal.

        Raises RuntimeError with the node's reason when it refuses them or does not answer.
        """
        from rcl_interfaces.srv import SetParametersAtomically
        from rclpy.parameter import Parameter
        client = self.node.create_client(SetParametersAtomically,
                                         f'{node}/set_parameters_atomically')
        try:
            if not self.spin_until(client.service_is_ready, timeout):
                raise RuntimeError(f'{node} offers no parameter service')
            future = client.call_async(SetParametersAtomically.Request(parameters=[
                Parameter(name, value=value).to_parameter_msg()
                for name, value in values.items()]))
            if not self.spin_until(future.done, timeout):
                raise RuntimeError(f'{node} did not answer the parameters {sorted(values)}')
            result = future.result().result
            if not result.successful:
                raise RuntimeError(f'{node} refused {values}: {result.reason}')
        finally:
            self.node.destroy_client(client)

    def close(self):
        """Shut the client down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def plot_episode(observer, path, title):
    """Write a PNG: the head's path seen from above with the feasible region, and over time."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figure, (top, over_time) = plt.subplots(1, 2, figsize=(12, 5))
    if observer.feasible:
        cells = list(zip(*observer.feasible))
        top.scatter(cells[1], cells[0], s=12, c='#c8e6c9', marker='s', label='reachable head')
    if observer.heads:
        _, xs, ys, _ = zip(*observer.heads)
        top.plot(ys, xs, '-', color='#1565c0', label='head')
        top.plot(ys[0], xs[0], 'o', color='#1565c0')
        top.plot(ys[-1], xs[-1], '*', color='#1565c0', markersize=12)
    for constraint in observer.constraints:
        if constraint.body_part == 'head' and constraint.dimension == 'x':
            top.axhline(constraint.value, color='#c62828', linestyle='--',
                        label=f'learned {constraint.describe()}')
        if constraint.body_part == 'head' and constraint.dimension == 'y':
            top.axvline(constraint.value, color='#ef6c00', linestyle='--',
                        label=f'learned {constraint.describe()}')
    top.plot(0, 0, 's', color='black', label='Baxter')
    top.set_xlabel('y in base (m), to the left of the robot')
    top.set_ylabel('x in base (m): away from the robot')
    top.invert_xaxis()
    top.set_title('seen from above')
    top.legend(fontsize=7, loc='upper right')
    if observer.heads:
        times, xs, ys, _ = zip(*observer.heads)
        over_time.plot(times, xs, label='head x')
        over_time.plot(times, ys, label='head y')
    for stamp, request in observer.requests:
        over_time.axvline(stamp, color='grey', alpha=0.4)
        over_time.text(stamp, over_time.get_ylim()[1], f' {request.action} {request.amount:g}',
                       rotation=90, va='top', fontsize=7)
    over_time.set_xlabel('simulated time (s)')
    over_time.set_ylabel('m')
    over_time.set_title('head position and requests')
    over_time.legend(fontsize=8)
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def build_parser():
    """Return the argument parser."""
    parser = argparse.ArgumentParser(prog='dressing_episode',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--profile', default='wheelchair_175',
                        help='simulated person (config/users): standing_162, standing_183, '
                             'wheelchair_175 (default)')
    parser.add_argument('--template', default='hat', help='dressing template (default hat)')
    parser.add_argument('--user-id', default='', help='knowledge base user (default: profile)')
    parser.add_argument('--start', default='', help='hips of the person at "x,y" in base')
    parser.add_argument('--limits', default='',
                        help='hidden limits instead of those of the profile, or "none"')
    parser.add_argument('--database', default='',
                        help='knowledge base file (default: OUTPUT/constraints.db)')
    parser.add_argument('--real-time-factor', type=float, default=3.0)
    parser.add_argument('--strategy', default='', help='nearest or uniform pose selection')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--tracking-loss-after-motion', type=float, default=-1.0,
                        help='lose tracking for 2 s this many simulated seconds after the '
                             'arm first starts moving (the arm occluding the Kinect)')
    parser.add_argument('--occlusion', action='store_true',
                        help='the simulated Kinect loses the joints behind the arm and the '
                             'garment it holds, as a depth camera does')
    parser.add_argument('--untracked-joints', default='', metavar='NAMES',
                        help='joints the simulated tracker never reports, comma-separated '
                             '(an upper-body tracker: left_knee,left_foot,right_knee,'
                             'right_foot)')
    parser.add_argument('--reachability-cache', default='',
                        help='folder of cached maps (default: $ROS_HOME/baxter_dressing/...)')
    parser.add_argument('--timeout', type=float, default=300.0, help='wall seconds at most')
    parser.add_argument('--output', default='output', help='folder for logs, PNGs, report')
    parser.add_argument('--quiet', action='store_true', help='print only the report')
    parser.add_argument('--no-figures', dest='figures', action='store_false',
                        help='leave out final_scene.png and episode.png (drawing them takes '
                             'about a second; dressing_evaluate leaves them out unless told)')
    parser.add_argument('--hardware', action='store_true',
                        help='a real robot: leave out arm_sim and skeleton_publisher and run '
                             'every node on the wall clock (a driver and a skeleton source '
                             'keeping docs/driver_contract.md must be running)')
    parser.add_argument('--record', action='store_true',
                        help='record every topic into OUTPUT/episode.mcap (dressing_record; '
                             'ros2 bag info/play and Foxglove read it)')
    parser.add_argument('--bridge', action='store_true',
                        help='with --hardware: start ros2_control_bridge in front of a '
                             'ros2_control joint_trajectory_controller')
    for name, (default, text) in load_switches(config_path('bringup.yaml')).items():
        if default:
            parser.add_argument(f'--no-{name}', dest=f'switch_{name}', action='store_false',
                                help=f'leave out {text}')
        else:
            parser.add_argument(f'--{name}', dest=f'switch_{name}', action='store_true',
                                help=f'start {text}')
    parser.add_argument('--web-port', type=int, default=None,
                        help='port of the caregiver page (default 8080, 0: any free port)')
    parser.add_argument('--language', default='',
                        help='espeak-ng voice of the person (default en)')
    return parser


DEFAULT_WEB_PORT = 8080


def _port_taken(port):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind(('127.0.0.1', port))
        except OSError:
            return True
    return False


def web_port(args):
    """
    Return the caregiver page's port parameter ('' for the parameter file's 8080).

    Without --web-port and with 8080 taken (another episode running, say), any free port:
    the episode must not fail for want of its page; the page's log line names the port.
    """
    if args.web_port is not None:
        return args.web_port
    if getattr(args, 'switch_web', False) and _port_taken(DEFAULT_WEB_PORT):
        print(f'dressing_episode: port {DEFAULT_WEB_PORT} is taken; the caregiver page takes '
              f'a free port (logs/caregiver_web.log says which)', file=sys.stderr)
        return 0
    return ''


def run(args):
    """Run one episode; return (exit code, report dict or None)."""
    output = private_directory(args.output)  # logs, pictures, the report: a person's data
    private_directory(output / 'logs')
    description = config_path('bringup.yaml')
    nodes, arguments = load_description(description)
    nodes = switched_on(nodes, {name for name in load_switches(description)
                                if getattr(args, f'switch_{name}')})
    sim_time = not args.hardware
    if args.hardware:
        nodes = [node for node in nodes if not node.simulation]
        if args.bridge:
            nodes.append(load_bridge(description))
    elif args.bridge:
        print('dressing_episode: --bridge needs --hardware', file=sys.stderr)
        return EXIT_ERROR, None
    if args.hardware and not args.user_id:
        print("dressing_episode: --hardware needs --user-id: the real person's knowledge-base "
              "key (a simulated profile's name would file their constraints under it)",
              file=sys.stderr)
        return EXIT_ERROR, None
    user_id = args.user_id or profile_name(args.profile)
    database = args.database or str(output / 'constraints.db')
    values = {
        'profile': args.profile, 'start': args.start, 'limits': args.limits,
        'template': args.template, 'user_id': user_id,
        'database': database,
        # The outbox feeds this knowledge base only: evidence never reaches another one.
        'outbox': f'{database}.outbox.json',
        'real_time_factor': args.real_time_factor, 'strategy': args.strategy,
        'seed': args.seed, 'reachability_cache': args.reachability_cache,
        'tracking_loss_after_motion': (args.tracking_loss_after_motion
                                       if args.tracking_loss_after_motion >= 0 else ''),
        'occlusion': True if args.occlusion else '',
        'untracked_joints': args.untracked_joints,
        'web_port': web_port(args),
        'language': args.language,
        # Without an audio device every utterance is a WAV beside the report.
        'speech_output': str(output / 'speech'),
        # Each person's last scene picture for the caregiver page, beside their knowledge base.
        'scene_directory': str(pathlib.Path(database).parent / 'scenes'),
    }
    env = simulation_environment(description) if not args.hardware else dict(os.environ)
    # With --hardware the driver and the tracker may run on the robot's computer: the
    # environment's ROS_DOMAIN_ID and discovery range are used as they are.
    overrides = node_overrides(arguments, values)
    if args.hardware:
        overrides = {name: parameters for name, parameters in overrides.items()
                     if name in {node.name for node in nodes}}
    recorder = start_recorder(output, env) if args.record else None
    processes = start_nodes(nodes, overrides, output / 'logs', env, sim_time)
    supervisor = Supervisor(nodes, overrides, output / 'logs', env, sim_time, processes)
    observer = None
    report = None
    code = EXIT_ERROR
    began = time.monotonic()
    try:
        observer = Observer(verbose=not args.quiet, sim_time=sim_time)
        response = observer.call(
            'executive/start', timeout=60.0, retry_every=START_RETRY_SECONDS,
            alive=lambda: all(process.poll() is None for process, _ in processes.values()),
            # The answer lost, the episode may be over before a call made again (at a factor
            # of 5 a hat episode takes under 2 s): then that call would find the hat on the
            # head and be refused. The executive's first words or its report say it began.
            seen=observer.episode_seen)
        if not (episode_started(response) or observer.episode_seen()):
            dead = [f'{name} (exit code {process.poll()})'
                    for name, (process, _) in processes.items() if process.poll() is not None]
            print(f'dressing_episode: could not start the episode '
                  f'({response.message if response else "no executive"}); '
                  f'stopped nodes: {", ".join(dead) or "none"}; logs in {output / "logs"}',
                  file=sys.stderr)
            return EXIT_ERROR, None
        episode_began, episode_began_clock = time.monotonic(), observer.now()
        remaining = args.timeout - (time.monotonic() - began)
        memory = MemorySampler(processes)

        def watch():
            memory.sample()
            supervisor.check()
        ended = observer.spin_until(lambda: observer.report is not None or supervisor.fatal,
                                    remaining, every=watch)
        if supervisor.fatal:
            print(f'dressing_episode: {supervisor.fatal}', file=sys.stderr)
            return EXIT_ERROR, None
        if not ended:
            print(f'dressing_episode: no report within {args.timeout:.0f} s; '
                  f'logs in {output / "logs"}', file=sys.stderr)
            return EXIT_ERROR, None
        observer.spin_until(lambda: False, 0.5)
        report = observer.report
        recorded = observer
        snapshot = observer.call('arm_sim/snapshot', timeout=10.0,
                                 retry_every=5.0) if sim_time and args.figures else None
        if snapshot is not None and snapshot.success:
            write_private_file(output, 'final_scene.png',
                               pathlib.Path(snapshot.message).read_bytes(), replace=True)
        data = json.loads(encode(report))
        if any(node.name == 'speech' for node in nodes):
            data['speech'] = spoken(output / 'speech', observer)
        data.update(real_time_figures(observer.report_arrived_clock - episode_began_clock,
                                      observer.report_arrived - episode_began,
                                      args.real_time_factor if sim_time else None))
        memory.last = 0.0
        memory.sample()
        data['peak_memory_mb'] = memory.peaks()
        data['cpu_seconds'] = memory.cpu_seconds()
        # Everything the nodes had to say is in: they stop before the plot is drawn, so
        # that they neither slow it down nor spend the CPU of a world nobody watches.
        observer.close()
        observer = None
        stop_nodes(processes)
        if args.figures:
            plot_episode(recorded, output / 'episode.png',
                         f'{report.template} for {report.user_id}: '
                         f'{"success" if report.success else "failure"}, '
                         f'{report.duration:.1f} s, {report.interactions} requests')
        data['wall_time'] = time.monotonic() - began
        if recorder is not None:
            data['recording'] = str(output / 'episode.mcap')
        write_private_file(output, 'report.json', json.dumps(data, indent=2), replace=True)
        print_report(data)
        code = EXIT_SUCCESS if report.success else EXIT_FAILED
        return code, data
    finally:
        if observer is not None:
            observer.close()
        stop_nodes(processes)
        if recorder is not None:
            stop_nodes(recorder, timeout=10.0)  # after the nodes: their last words too


def start_recorder(output, env):
    """Start dressing_record writing OUTPUT/episode.mcap; return it as stop_nodes takes it."""
    path = output / 'episode.mcap'
    if path.exists():
        path.unlink()  # a fresh recording of this run, as every other output file
    log = open(output / 'logs' / 'record.log', 'a')
    process = subprocess.Popen(
        [sys.executable, '-m', 'baxter_dressing.tools.record', '--output', str(path)],
        stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
        env=dict(env, PYTHONUNBUFFERED='1'))
    return {'record': (process, log)}


def spoken(folder, observer, settle=3.0):
    """
    Return what the speech node said this episode: [{file, text, kind, seconds}, ...].

    Read from its manifest (``utterances.jsonl``) once the closing announcement is in, or
    after ``settle`` seconds; files are relative to the output folder.
    """
    manifest = pathlib.Path(folder) / 'utterances.jsonl'

    def read():
        try:
            lines = manifest.read_text(encoding='utf-8').splitlines()
        except OSError:
            return []
        entries = []
        for line in lines:
            try:
                entries.append(json.loads(line))
            except ValueError:
                continue  # a line being written
        return entries

    observer.spin_until(lambda: any(entry.get('kind') == 'closing' for entry in read()),
                        settle)
    return [dict(entry, file=f'speech/{entry["file"]}') for entry in read()
            if isinstance(entry, dict) and 'file' in entry]


def real_time_figures(simulated, wall, asked):
    """
    Return the episode's real-time figures for its report.

    ``simulated`` seconds passed on the ROS clock between the start's answer and the report's
    arrival, and ``wall`` seconds; ``asked`` is the factor asked of arm_sim (None on the wall
    clock, where the factor is 1 by definition). The factor achieved is their ratio: a busy
    machine lowers it, since arm_sim waits for lagging nodes rather than let supervision see
    false silences. (Both clocks span the same interval: the report's ``duration`` ends when
    the episode does, before the garment has settled and the report is sent.)
    """
    achieved = round(simulated / wall, 2) if wall > 0 else None
    return {'episode_wall_time': round(wall, 2), 'asked_real_time_factor': asked,
            'achieved_real_time_factor': achieved}


def print_report(data):
    """Print the report's figures."""
    rows = [('success', data['success']), ('reason', data['reason']),
            ('hat on the head', data['hat_on_head']),
            ('garment on (simulator)', data.get('garment_worn')),
            ('simulated time', f'{data["duration"]:.1f} s'),
            ('wall time', f'{data["wall_time"]:.1f} s'),
            ('real-time factor', 'n/a' if data.get('achieved_real_time_factor') is None
             else f'{data["achieved_real_time_factor"]:.2f} achieved of '
                  f'{data.get("asked_real_time_factor") or 1:g} asked'),
            ('requests', data['interactions']), ('failed requests', data['failed_requests']),
            ('unanswered requests', data['unanswered_requests']),
            ('pauses', data['pauses']), ('replans', data['replans']),
            ('planning time', f'{data["planning_time"]:.2f} s'),
            ('min arm-body distance', 'n/a' if data['min_arm_body_distance'] is None
             else f'{data["min_arm_body_distance"]:.3f} m'),
            ('CPU time', ', '.join(
                f'{name} {seconds:.1f} s' for name, seconds in sorted(
                    data.get('cpu_seconds', {}).items(), key=lambda item: -item[1])[:5])
             or 'n/a'),
            ('frames, joints hidden', 'n/a' if data.get('frames') is None
             else f'{data["occluded_frames"]} of {data["frames"]}'),
            ('reachability map', 'n/a' if data.get('map_cells') is None
             else f'{data["map_cells"]} cells, ' + (
                 'cached' if data.get('map_cached')
                 else f'built in {data.get("map_build_seconds") or 0:.1f} s')),
            ('constraints learned', ', '.join(data['constraints_learned']) or 'none')]
    print('\nEpisode report')
    for name, value in rows:
        print(f'  {name:<22} {value}')
    for entry in data.get('speech', []):
        print(f'  {"spoken":<22} {entry["file"]} ({entry["seconds"]:.1f} s): {entry["text"]}')


def _terminate(signum, frame):
    raise SystemExit(EXIT_ERROR)


def profile_name(profile):
    """Return the ``name`` a profile (a name or a YAML path) gives its person."""
    import yaml
    try:
        data = yaml.safe_load(named_config(profile, 'users').read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError):
        return profile  # the node reports the unreadable profile
    name = data.get('name') if isinstance(data, dict) else None
    return str(name) if name else pathlib.Path(profile).stem


def main(argv=None):
    """Entry point of ``dressing_episode``."""
    os.umask(PRIVATE_UMASK)
    args = build_parser().parse_args(argv)
    # SIGTERM (e.g. from timeout or CI) still stops every node this command started.
    signal.signal(signal.SIGTERM, _terminate)
    code, _ = run(args)
    return code


if __name__ == '__main__':
    sys.exit(main())
