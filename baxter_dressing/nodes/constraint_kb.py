# SPDX-License-Identifier: Apache-2.0
"""
constraint_kb: each person's learned limitations, kept in SQLite across episodes.

Evidence from the executive arrives on /constraints/evidence; each record is applied in one
transaction (the paper's rules, from baxter_dressing.core.constraints) and acknowledged on
/constraints/evidence/ack with its id once committed. The current user's constraints are
published latched on /constraints and as RViz markers. Episode reports are logged in each
user's history and acknowledged on the same topic with their episode id; the report topic
is subscribed transient local, so a knowledge base that starts late still gets the last one.

Caregivers change what it holds only through it (the database has one writer): a
``caregiver_edit`` record on /constraint_kb/edit sets, deletes or resets a person's
constraints, is recorded in their history with who made it, and is answered on
/constraint_kb/edit/result. Every user with constraints and history is published latched
on /constraint_kb/people after every change.
"""

from dataclasses import asdict
import json
import math
import pathlib
import time

from baxter_dressing.core.records import (
    CaregiverEditRecord, check_user_id, ConstraintSetRecord, decode, EditResultRecord, encode,
    EpisodeReportRecord, EvidenceRecord, MAX_RECORD_BYTES, PeopleRecord, RecordError)
from baxter_dressing.nodes.common import (
    declare, GuardedNode, LATCHED, RateLimitedLog, RELIABLE, run, StartupError)
from baxter_dressing.storage.constraint_store import (
    ConstraintStore, default_database_path, StoreError)
from baxter_dressing.storage.private_files import write_private_file
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point
from rcl_interfaces.msg import SetParametersResult

from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

# Half-extent (m) of a constraint's slab across the axes it does not limit.
SLAB_HALF_WIDTH = 0.6
SLAB_THICKNESS = 0.01
PEOPLE_HISTORY = 50  # newest episodes and edits per person on /constraint_kb/people


def constraint_markers(constraints, frame_id, stamp, centre=(0.9, 0.0, 0.3)):
    """
    Return a MarkerArray: a thin translucent slab on each constraint's boundary.

    Red is a confident constraint, yellow an uncertain one; yaw constraints have no plane
    and are shown as text only.
    """
    markers = MarkerArray()
    clear = Marker()
    clear.header.frame_id = frame_id
    clear.action = Marker.DELETEALL
    markers.markers.append(clear)
    for index, constraint in enumerate(constraints):
        marker = Marker()
        marker.header.frame_id = frame_id
        marker.header.stamp = stamp
        marker.ns = f'constraints/{constraint.body_part}'
        marker.id = index
        confidence = constraint.confidence
        marker.color.r, marker.color.g, marker.color.b = 1.0, 1.0 - confidence, 0.0
        marker.color.a = 0.35
        marker.pose.orientation.w = 1.0
        position = list(centre)
        size = [2 * SLAB_HALF_WIDTH] * 3
        if constraint.dimension in ('x', 'y', 'z'):
            axis = 'xyz'.index(constraint.dimension)
            position[axis] = constraint.value
            size[axis] = SLAB_THICKNESS
            marker.type = Marker.CUBE
        else:
            marker.type = Marker.TEXT_VIEW_FACING
            marker.text = constraint.describe()
            size = [0.05, 0.05, 0.05]
        marker.pose.position = Point(x=position[0], y=position[1], z=position[2])
        marker.scale.x, marker.scale.y, marker.scale.z = size
        markers.markers.append(marker)
    return markers


class ConstraintKnowledgeBase(GuardedNode):
    """The constraint knowledge base node."""

    NODE_NAME = 'constraint_kb'

    def __init__(self):
        """Open the database and start serving; raise StartupError if it is unusable."""
        super().__init__(self.NODE_NAME)
        path = declare(self, 'database_path', '',
                       'SQLite file of the knowledge base; empty: '
                       '$ROS_HOME/baxter_dressing/constraints.db')
        self.user_id = declare(self, 'user_id', 'default',
                               'The person being dressed; changing it loads their constraints',
                               read_only=False)
        self.initial_confidence = declare(
            self, 'initial_confidence', 1.0,
            'Confidence of a newly inferred constraint (before any N_s or N_f count)',
            read_only=False, low=0.0, high=1.0)
        self.frame_id = declare(self, 'frame_id', 'base', 'Frame of the constraint markers')
        self.export_directory = declare(
            self, 'export_directory', '',
            'Where ~/export writes user JSON files; empty: beside the database')
        self.database_path = pathlib.Path(path) if path else default_database_path()
        try:
            check_user_id(self.user_id)
        except RecordError as error:
            raise StartupError(f'constraint knowledge base not started: {error}') from None
        try:
            self.store = ConstraintStore(self.database_path)
        except StoreError as error:
            raise StartupError(f'constraint knowledge base not started: {error}') from None
        if not 0.0 <= self.initial_confidence <= 1.0:
            raise StartupError(f'initial_confidence must be in [0, 1], got '
                               f'{self.initial_confidence}')
        self.rejections = 0
        self._complaints = RateLimitedLog(self.get_logger())
        self.constraints_publisher = self.create_publisher(String, 'constraints', LATCHED)
        self.markers_publisher = self.create_publisher(MarkerArray, 'constraints/markers',
                                                       LATCHED)
        self.ack_publisher = self.create_publisher(String, 'constraints/evidence/ack', RELIABLE)
        self.create_subscription(String, 'constraints/evidence', self.on_evidence, RELIABLE)
        self.create_subscription(String, 'dressing/episode', self.on_episode, LATCHED)
        self.people_publisher = self.create_publisher(String, '~/people', LATCHED)
        self.edit_result_publisher = self.create_publisher(String, '~/edit/result', RELIABLE)
        self.create_subscription(String, '~/edit', self.on_edit, RELIABLE)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.create_service(Trigger, '~/export', self.on_export)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.publish_constraints()
        self.publish_people()
        self.get_logger().info(
            f'constraint knowledge base at {self.database_path}, user {self.user_id!r} with '
            f'{len(self.store.constraints(self.user_id))} constraints')

    def destroy_node(self):
        """Close the database with the node."""
        store = getattr(self, 'store', None)
        if store is not None:
            store.close()
        return super().destroy_node()

    def diagnostics(self):
        """Return the database in use and the records refused."""
        return DiagnosticStatus.OK, f'user {self.user_id}', {
            'database': str(self.database_path), 'user': self.user_id,
            'rejected records': self.rejections}

    def _reject(self, kind, reason):
        self.rejections += 1
        self._complaints.warn(kind, f'rejected {kind} ({self.rejections} rejected so far): '
                                    f'{reason}')

    def publish_constraints(self):
        """Publish the current user's constraints (JSON and markers), latched."""
        constraints = self.store.constraints(self.user_id)
        self.constraints_publisher.publish(
            String(data=encode(ConstraintSetRecord(self.user_id, constraints))))
        self.markers_publisher.publish(constraint_markers(
            constraints, self.frame_id, self.get_clock().now().to_msg()))

    def publish_people(self):
        """Publish every user with constraints and history, latched (the current one too)."""
        text = encode(PeopleRecord(self.user_id, self._people(PEOPLE_HISTORY)))
        if len(text) > MAX_RECORD_BYTES:  # many people: the newest few of each history
            text = encode(PeopleRecord(self.user_id, self._people(3)))
        self.people_publisher.publish(String(data=text))

    def _people(self, history):
        """Return the store's people, with the current user even before they are stored."""
        people = self.store.people(history)
        if all(person['user_id'] != self.user_id for person in people):
            people.append({'user_id': self.user_id, 'constraints': [], 'episodes': [],
                           'edits': []})
        return sorted(people, key=lambda person: person['user_id'])

    def on_edit(self, message):
        """Apply a caregiver's edit in one transaction, record who made it, answer it."""
        try:
            record = decode(message.data, CaregiverEditRecord)
        except RecordError as error:
            self._reject('caregiver edit', str(error))
            return
        success, text = self._apply_edit(record)
        self.edit_result_publisher.publish(String(data=encode(
            EditResultRecord(record.id, success, text[:1000]))))
        if not success:
            return
        self.get_logger().info(f'caregiver edit {record.id} by {record.who!r}: {text}')
        if record.user_id == self.user_id:
            self.publish_constraints()
        self.publish_people()

    def _apply_edit(self, record):
        """Return (success, message) of applying one caregiver edit."""
        user, who = record.user_id, record.who
        try:
            if record.action == 'set':
                self.store.set_constraint(user, record.constraint, who=who)
                return True, f'{user}: set {record.constraint.describe()}'
            if record.action == 'delete':
                key = record.constraint.key
                if not self.store.delete_constraint(user, key, who=who):
                    return False, f'{user} has no constraint {key[0]}.{key[1]} {key[2]}'
                return True, f'{user}: deleted {key[0]}.{key[1]} {key[2]}'
            if user not in self.store.users():
                return False, f'no user {user} in the knowledge base'
            return True, f'{user}: deleted {self.store.reset(user, who=who)} constraints'
        except (StoreError, ValueError) as error:
            return False, f'not changed: {error}'

    def on_evidence(self, message):
        """Apply one evidence record in one transaction, then acknowledge it."""
        try:
            record = decode(message.data, EvidenceRecord)
        except RecordError as error:
            self._reject('evidence', str(error))
            return
        try:
            _, new = self.store.apply(record.user_id, record.id, record.evidence,
                                      self.initial_confidence)
        except ValueError as error:
            self._reject('evidence', str(error))
            return
        except StoreError as error:
            # Not acknowledged: the sender keeps it and may resend.
            self.get_logger().error(f'evidence {record.id} not stored: {error}')
            return
        self.ack_publisher.publish(String(data=record.id))
        if new:
            self.get_logger().info(f'evidence {record.id}: {len(record.evidence)} observations '
                                   f'for user {record.user_id!r}')
        if record.user_id == self.user_id:
            self.publish_constraints()
        if new:
            self.publish_people()

    def on_episode(self, message):
        """Log a finished episode in the user's history, then acknowledge it."""
        try:
            record = decode(message.data, EpisodeReportRecord)
        except RecordError as error:
            self._reject('episode report', str(error))
            return
        try:
            self.store.add_episode(record.user_id, asdict(record))
        except ValueError as error:
            self._reject('episode report', str(error))
            return
        except StoreError as error:
            # Not acknowledged: the executive keeps the report and resends it.
            self.get_logger().error(f'episode {record.episode_id} not logged: {error}')
            return
        self.ack_publisher.publish(String(data=record.episode_id))
        self.publish_people()

    def on_reset(self, request, response):
        """Delete every constraint of the current user."""
        try:
            count = self.store.reset(self.user_id, who='~/reset service')
        except StoreError as error:
            response.success, response.message = False, str(error)
            return response
        self.publish_constraints()
        self.publish_people()
        response.success = True
        response.message = f'deleted {count} constraints of user {self.user_id!r}'
        self.get_logger().info(response.message)
        return response

    def on_export(self, request, response):
        """Write the current user's constraints and history to a new 0600 JSON file."""
        folder = (pathlib.Path(self.export_directory) if self.export_directory
                  else self.database_path.parent)
        stamp = time.strftime('%Y%m%d-%H%M%S')
        try:
            data = json.dumps(self.store.export_user(self.user_id), indent=2)
            target = write_private_file(folder, f'{self.user_id}-{stamp}.json', data)
        except (OSError, StoreError, ValueError) as error:
            response.success, response.message = False, f'export failed: {error}'
            return response
        response.success, response.message = True, str(target)
        return response

    def on_parameters(self, parameters):
        """Switch user when ``user_id`` changes; refuse changes that cannot apply live."""
        for parameter in parameters:
            if parameter.name == 'user_id':
                try:
                    check_user_id(parameter.value)
                except RecordError as error:
                    return SetParametersResult(successful=False, reason=str(error))
            elif parameter.name == 'database_path':
                return SetParametersResult(successful=False,
                                           reason='database_path is read at start-up only')
            elif parameter.name == 'initial_confidence':
                value = parameter.value
                if not isinstance(value, float) or not 0.0 <= value <= 1.0 or math.isnan(value):
                    return SetParametersResult(successful=False,
                                               reason='initial_confidence must be in [0, 1]')
        for parameter in parameters:
            if parameter.name == 'user_id' and parameter.value != self.user_id:
                self.user_id = parameter.value
                self.get_logger().info(f'switched to user {self.user_id!r}')
                self.publish_constraints()
                self.publish_people()
            elif parameter.name == 'initial_confidence':
                self.initial_confidence = parameter.value
        return SetParametersResult(successful=True)


def main(args=None):
    """Run the constraint_kb node."""
    run(ConstraintKnowledgeBase, args)


if __name__ == '__main__':
    main()
