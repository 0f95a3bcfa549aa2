# SPDX-License-Identifier: Apache-2.0
"""
Trials of one simulated person with the nodes kept running between them.

dressing_evaluate's Table 1 runs many trials of the same person (one of two profiles),
which differ only in where the person starts, their hidden limits, the pose selection
strategy and the seed. Starting the six nodes for each one costs about as much CPU as the
trial itself (each process imports rclpy, numpy and pybullet and loads the robot), so a
``Session`` starts them once and begins each trial as a fresh world would:

1. ``/arm_sim/reset``: the arm still at the neutral pose, a new garment in the gripper;
2. the person's parameters set on ``skeleton_publisher`` (``start_override``,
   ``limits_override``, ``seed``): a new simulated person steps in where the trial says;
3. the executive's ``selection_strategy`` set;
4. ``/constraint_kb/reset``: the knowledge base forgets what the person taught (each trial
   of the paper begins with an empty one);
5. once vision sees the person at their new place and the knowledge base's empty record
   has arrived, ``/executive/start``, and the report of that episode is awaited.

What carries over from one trial to the next is what a robot kept running would keep:
vision's and the planner's processes (the planner's cached maps and remembered IK
solutions, the seeds' streams going on), the simulated clock. A node that crashes is
started again, as in dressing_episode.
"""

import json
import math
import pathlib
import time

from baxter_dressing.bringup_description import load_description, node_overrides
from baxter_dressing.core.records import encode
from baxter_dressing.resources import config_path, named_config
from baxter_dressing.sim.simulated_user import load_profile
from baxter_dressing.storage.private_files import private_directory, write_private_file
from baxter_dressing.tools.episode import (
    MemorySampler, Observer, real_time_figures, simulation_environment, start_nodes,
    stop_nodes, Supervisor)

SIMULATED_NODES = ('arm_sim', 'skeleton_publisher', 'vision', 'constraint_kb', 'arm_planner',
                   'executive')
PLACE_TOLERANCE = 0.10  # m: the torso seen this near the trial's start is the new person


class SessionError(RuntimeError):
    """The session's nodes could not be started or reset; the message says why."""


class Session:
    """One person's nodes, started once; ``trial`` runs one episode as a fresh world would."""

    def __init__(self, output, profile, template, real_time_factor, cache, seed=0,
                 occlusion=False):
        """
        Start the nodes for ``profile`` (a name in config/users or a path) and ``template``.

        Logs go to OUTPUT/logs, the session's knowledge base is OUTPUT/constraints.db.
        Raises SessionError when a node cannot start or the episode's services never come.
        """
        self.output = private_directory(output)
        private_directory(self.output / 'logs')
        self.profile = profile
        self.start = tuple(load_profile(named_config(profile, 'users')).start)
        self.real_time_factor = real_time_factor
        description = config_path('bringup.yaml')
        nodes, arguments = load_description(description)
        nodes = [node for node in nodes if node.name in SIMULATED_NODES]
        database = str(self.output / 'constraints.db')
        self.user_id = pathlib.Path(profile).stem if profile.endswith(('.yaml', '.yml')) \
            else profile
        values = {'profile': profile, 'template': template, 'user_id': self.user_id,
                  'database': database, 'outbox': f'{database}.outbox.json',
                  'real_time_factor': real_time_factor, 'seed': seed,
                  'reachability_cache': str(cache), 'occlusion': True if occlusion else '',
                  'scene_directory': str(self.output / 'scenes')}
        env = simulation_environment(description)
        overrides = node_overrides(arguments, values)
        self.processes = start_nodes(nodes, overrides, self.output / 'logs', env, True)
        self.supervisor = Supervisor(nodes, overrides, self.output / 'logs', env, True,
                                     self.processes)
        self.observer = None
        self.trials = 0
        try:
            self.observer = Observer(verbose=False, sim_time=True)
        except BaseException:
            self.close()
            raise

    def _alive(self):
        return all(process.poll() is None for process, _ in self.processes.values())

    def _call(self, service, timeout=30.0):
        response = self.observer.call(service, timeout=timeout, alive=self._alive,
                                      retry_every=5.0)
        if response is None or not response.success:
            raise SessionError(f'{service}: '
                               f'{response.message if response else "no answer"}; logs in '
                               f'{self.output / "logs"}')
        return response

    def _reset(self, start, limits, strategy, seed):
        """Begin a trial: arm and garment, the person, the strategy, the knowledge base."""
        self._call('arm_sim/reset')
        try:
            self.observer.set_parameters('skeleton_publisher', {
                'start_override': start, 'limits_override': limits, 'seed': int(seed)})
            self.observer.set_parameters('executive', {'selection_strategy': strategy})
        except RuntimeError as error:
            raise SessionError(str(error)) from None
        self.observer.constraints_record = None
        self._call('constraint_kb/reset')
        where = self.start if not start else tuple(float(v) for v in start.split(','))
        reset_at = self.observer.now()

        def ready():
            record = self.observer.constraints_record
            torso = self.observer.torso
            return (record is not None and record.user_id == self.user_id
                    and not record.constraints and torso is not None
                    and math.dist(torso[:2], where) < PLACE_TOLERANCE
                    and self.observer.now() > reset_at + 0.6)  # vision's gamma, and more
        if not self.observer.spin_until(ready, 30.0, every=self.supervisor.check):
            raise SessionError(f'the person at {where} or the empty knowledge base not seen '
                               f'within 30 s of the reset; logs in {self.output / "logs"}')

    def trial(self, folder, start='', limits='none', strategy='nearest', seed=0,
              timeout=300.0):
        """
        Run one trial; write FOLDER/report.json and return the report as a dict.

        ``start`` ("x,y", empty: the profile's), ``limits`` (as limits_override), the
        executive's ``strategy`` and the person's ``seed`` say what the trial is.
        """
        folder = private_directory(folder)
        began = time.monotonic()
        self._reset(start, limits, strategy, seed)
        observer = self.observer
        observer.report = None
        response = observer.call('executive/start', timeout=60.0, alive=self._alive,
                                 retry_every=5.0, seen=lambda: observer.report is not None)
        episode = (response.message.split()[1] if response is not None and response.success
                   else None)
        if episode is None and observer.report is None:
            raise SessionError(f'the episode did not start '
                               f'({response.message if response else "no answer"})')
        episode_began, episode_began_clock = time.monotonic(), observer.now()
        memory = MemorySampler(self.processes)

        def ended():
            report = observer.report
            return self.supervisor.fatal or (report is not None and (
                episode is None or report.episode_id == episode))

        def watch():
            memory.sample()
            self.supervisor.check(say=lambda text: None)
        if not observer.spin_until(ended, timeout - (time.monotonic() - began), every=watch):
            raise SessionError(f'no report within {timeout:.0f} s; logs in '
                               f'{self.output / "logs"}')
        if self.supervisor.fatal:
            raise SessionError(self.supervisor.fatal)
        data = json.loads(encode(observer.report))
        data.update(real_time_figures(observer.report_arrived_clock - episode_began_clock,
                                      observer.report_arrived - episode_began,
                                      self.real_time_factor))
        memory.last = 0.0
        memory.sample()
        data['peak_memory_mb'] = memory.peaks()
        data['cpu_seconds'] = memory.cpu_seconds()
        data['wall_time'] = time.monotonic() - began
        data['session_trial'] = self.trials
        self.trials += 1
        write_private_file(folder, 'report.json', json.dumps(data, indent=2), replace=True)
        return data

    def close(self):
        """Stop the observer and every node."""
        if self.observer is not None:
            self.observer.close()
            self.observer = None
        stop_nodes(self.processes)

    def __enter__(self):
        """Return the session."""
        return self

    def __exit__(self, *exc):
        """Stop everything."""
        self.close()
