# SPDX-License-Identifier: Apache-2.0
"""A corpus of bad inputs for every record, shared by the ROS-free and the system tests."""

import json

SCHEMA = 'baxter_dressing/{}/1'
POSE = {'position': [1.0, 0.0, 0.5], 'orientation': [0.0, 0.0, 1.0, 0.0]}
TOLERANCE = [0.05, 0.05, 0.05, 0.3, 0.3, 0.3, 0.3]


def record(kind, **fields):
    """Return the JSON text of a record of ``kind`` with ``fields``."""
    return json.dumps({'schema': SCHEMA.format(kind), **fields})


def text_corpus():
    """Return (name, text) pairs that no record topic may choke on."""
    deep = '[' * 10000 + ']' * 10000
    return [
        ('empty', ''), ('null', 'null'), ('list', '[]'), ('object', '{}'),
        ('number schema', '{"schema": 1}'), ('deep list', deep),
        ('deep object', '{"a":' * 5000 + '1' + '}' * 5000),
        ('huge', '{"schema": "' + 'x' * 600_000 + '"}'),
        ('big integer', '{"schema": "baxter_dressing/request/1", "id": "a", "action": "up", '
                        '"body_part": "head", "amount": ' + '9' * 5000 + '}'),
        ('not json', '{not json'), ('escapes', '\x1b[31m\x1b]0;pwned\x07'),
        ('nul', 'abc\x00def'), ('sql', "'; DROP TABLE constraints; --"),
        ('unicode', '\U0001F600' * 1000), ('other schema', record('hat', state='held')),
        ('future version', json.dumps({'schema': 'baxter_dressing/request/99'})),
    ]


def record_corpus():
    """Return (name, text) pairs: well-formed JSON records with absurd or hostile content."""
    evidence = {'kind': 'shortfall', 'body_part': 'head', 'dimension': 'x', 'relation': '>',
                'value': 0.9}
    return [
        ('evidence NaN', record('evidence', id='e1', user_id='a', evidence=[
            dict(evidence, value=float('nan'))]).replace('NaN', 'NaN')),
        ('evidence Infinity', record('evidence', id='e2', user_id='a', evidence=[
            dict(evidence, value=float('inf'))])),
        ('evidence 1e308', record('evidence', id='e3', user_id='a', evidence=[
            dict(evidence, value=1e308)])),
        ('evidence yaw 1e9', record('evidence', id='e4', user_id='a', evidence=[
            dict(evidence, dimension='yaw', value=1e9)])),
        ('evidence repeated', record('evidence', id='e5', user_id='a',
                                     evidence=[evidence] * 10000)),
        ('evidence path user', record('evidence', id='e6', user_id='../../etc/x',
                                      evidence=[evidence])),
        ('evidence nul user', record('evidence', id='e7', user_id='a\x00b', evidence=[evidence])),
        ('evidence escape user', record('evidence', id='e8', user_id='\x1b[2J',
                                        evidence=[evidence])),
        ('evidence long user', record('evidence', id='e9', user_id='u' * 1_000_000,
                                      evidence=[evidence])),
        ('evidence long id', record('evidence', id='i' * 400_000, user_id='a',
                                    evidence=[evidence])),
        ('evidence sql user', record('evidence', id='e10', user_id="a'; DROP TABLE users;--",
                                     evidence=[evidence])),
        ('evidence unknown part', record('evidence', id='e11', user_id='a', evidence=[
            dict(evidence, body_part='tail')])),
        ('evidence bool value', record('evidence', id='e12', user_id='a', evidence=[
            dict(evidence, value=True)])),
        ('report huge transcript', record(
            'episode_report', episode_id='x1', user_id='a', template='hat', success=True,
            reason='r', duration=1.0, interactions=0, failed_requests=0,
            unanswered_requests=0, pauses=0, replans=0, goals_done=1, goals_total=1,
            planning_time=0.0, transcript=['line ' * 80] * 3000)),
        ('report negative duration', record(
            'episode_report', episode_id='x2', user_id='a', template='hat', success=True,
            reason='r', duration=-5.0, interactions=0, failed_requests=0,
            unanswered_requests=0, pauses=0, replans=0, goals_done=1, goals_total=1,
            planning_time=0.0)),
        ('report path user', record(
            'episode_report', episode_id='x3', user_id='/etc/passwd', template='hat',
            success=True, reason='r', duration=1.0, interactions=0, failed_requests=0,
            unanswered_requests=0, pauses=0, replans=0, goals_done=1, goals_total=1,
            planning_time=0.0)),
        ('plan tolerance 1e300', record('plan_request', id='p1', goal={
            'pose': POSE, 'tolerance': [1e300] * 7})),
        ('plan far goal', record('plan_request', id='p2', goal={
            'pose': dict(POSE, position=[1e6, 0.0, 0.0]), 'tolerance': TOLERANCE})),
        ('plan zero quaternion', record('plan_request', id='p3', goal={
            'pose': dict(POSE, orientation=[0.0, 0.0, 0.0, 0.0]), 'tolerance': TOLERANCE})),
        ('plan short start', record('plan_request', id='p4', goal={
            'pose': POSE, 'tolerance': TOLERANCE}, start=[0.0, 1.0, 2.0])),
        ('map binary template', record('reachability_request', id='m1', template='/bin/ls')),
        ('map path template', record('reachability_request', id='m2',
                                     template='../../../../etc/passwd')),
        ('map unknown template', record('reachability_request', id='m3', template='kilt')),
        ('expectation many parts', record('expectation', id='x', expected=[{
            'body_part': 'head', 'pose': POSE, 'tolerance': TOLERANCE}] * 10000)),
        ('expectation negative timeout', record('expectation', id='x2', expected=[],
                                                respond_within=-1.0, timeout=-1.0)),
        ('request huge amount', record('request', id='r1', action='forwards', body_part='torso',
                                       amount=1e9, text='t')),
        ('request negative amount', record('request', id='r2', action='forwards',
                                           body_part='torso', amount=-1.0)),
        ('request turn arm', record('request', id='r3', action='turn_left',
                                    body_part='left_arm', amount=30.0)),
        ('verdict unknown id', record('verdict', id='nobody', outcome='complied', actual={})),
        ('status weird id', record('trajectory_status', trajectory_id='../../x',
                                   status='succeeded')),
        ('status future id', record('trajectory_status', trajectory_id='99999999999.5',
                                    status='succeeded')),
        ('constraints path user', record('constraints', user_id='../x', constraints=[])),
        # Well formed, for another user: it once took the place of this user's (latched, sent
        # once), and the next episode waited for constraints that never came.
        ('constraints another user', record('constraints', user_id='someone_else',
                                            constraints=[])),
        ('hat far', record('hat', state='on_head', position=[1e9, 0.0, 0.0])),
        ('safety NaN', '{"schema": "baxter_dressing/safety/1", "trajectory_id": "1.0", '
                       '"min_distance": NaN}'),
    ]
