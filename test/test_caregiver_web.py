# SPDX-License-Identifier: Apache-2.0
"""The caregiver page's HTTP rules and live state, on aiohttp's test server (no ROS)."""

import asyncio
import io
import json
import os

from aiohttp.test_utils import TestClient, TestServer
from baxter_dressing.caregiver.scenes import SceneError, Scenes
from baxter_dressing.caregiver.web import edit_record, Hub, make_app, served_hosts
from baxter_dressing.core.records import RecordError
import pytest

CSRF = 'csrf-for-the-test'


def serve(checks, host='127.0.0.1', token='', backend=None, scenes=None):
    """Run ``checks(client, port)`` against the app on a test server; return its result."""
    async def main():
        holder = {}

        def build(port):
            return make_app(Hub(), backend, host, port, token, csrf_token=CSRF, scenes=scenes)
        # The app must know its port for the Host rule: bind first, then build.
        server = TestServer(build(0), host='127.0.0.1', port=0)
        await server.start_server()
        port = server.port
        await server.close()
        server = TestServer(build(port), host='127.0.0.1', port=port)
        client = TestClient(server)
        await client.start_server()
        try:
            holder['result'] = await checks(client, port)
        finally:
            await client.close()
        return holder['result']
    return asyncio.run(main())


def test_served_hosts():
    """Loopback answers to its three names at the port; another address to itself only."""
    assert served_hosts('127.0.0.1', 8080) == {'127.0.0.1:8080', 'localhost:8080',
                                               '[::1]:8080'}
    assert served_hosts('192.0.2.7', 81, ['robot.local']) == {'192.0.2.7:81',
                                                              'robot.local:81'}


def test_wrong_host_header_is_refused():
    """DNS rebinding: a page of evil.example reaching 127.0.0.1 gets 421, not the page."""
    async def checks(client, port):
        good = await client.get('/', headers={'Host': f'localhost:{port}'})
        evil = await client.get('/api/state', headers={'Host': f'evil.example:{port}'})
        other_port = await client.get('/', headers={'Host': f'127.0.0.1:{port + 1}'})
        return good.status, await good.text(), evil.status, other_port.status
    status, page, evil, other_port = serve(checks)
    assert status == 200 and f'content="{CSRF}"' in page
    assert evil == 421 and other_port == 421


def test_state_changes_need_the_csrf_token_and_the_same_origin():
    """POST without X-CSRF-Token, with a wrong one, or from another origin: 403."""
    async def checks(client, port):
        host = {'Host': f'127.0.0.1:{port}'}
        answers = []
        for extra in ({}, {'X-CSRF-Token': 'guess'},
                      {'X-CSRF-Token': CSRF, 'Origin': 'http://evil.example'}):
            for path in ('/api/stop', '/api/start', '/api/users/alice/edit'):
                response = await client.post(path, headers={**host, **extra}, data='{}')
                answers.append((response.status, await response.text()))
        return answers
    answers = serve(checks)
    assert {status for status, _ in answers} == {403}
    assert 'CSRF' in answers[0][1] and 'cross-origin' in answers[-1][1]


def test_unknown_paths_404_and_markup_is_never_echoed():
    """404 for unknown paths; an id with markup in it is refused as plain, escaped text."""
    async def checks(client, port):
        headers = {'Host': f'127.0.0.1:{port}', 'X-CSRF-Token': CSRF}
        missing = await client.get('/admin', headers=headers)
        markup = await client.get('/users/%3Cscript%3Ealert(1)%3C%2Fscript%3E',
                                  headers=headers)
        edit = await client.post('/api/users/%3Cimg%20src%3Dx%20onerror%3Dalert(1)%3E/edit',
                                 headers=headers, data=json.dumps({'action': 'reset',
                                                                   'who': 'Ann'}))
        who = await client.post('/api/users/alice/edit', headers=headers,
                                data=json.dumps({'action': 'teleport', 'who': '<b>x</b>'}))
        return [(r.status, r.content_type, await r.text()) for r in (missing, markup, edit,
                                                                     who)]
    (missing, markup, edit, who) = serve(checks)
    assert missing[0] == 404 and markup[0] == 404
    assert edit[0] == 400 and edit[1] == 'text/plain'
    assert '<img' not in edit[2] and '&lt;img' in edit[2] and 'not a user id' in edit[2]
    assert who[0] == 400 and 'action must be one of' in who[2]
    for status, content_type, text in (missing, markup, edit, who):
        assert '<script' not in text and '<img' not in text


def test_token_when_bound_elsewhere():
    """Bound to another address, every request needs the token; the page sets a cookie."""
    with pytest.raises(ValueError, match='token is required'):
        make_app(Hub(), None, '192.0.2.7', 8080)

    async def checks(client, port):
        host = {'Host': f'192.0.2.7:{port}'}
        answers = {}
        answers['none'] = (await client.get('/', headers=host)).status
        answers['wrong'] = (await client.get('/?token=guess', headers=host)).status
        answers['post'] = (await client.post('/api/stop', headers={
            **host, 'X-CSRF-Token': CSRF})).status
        first = await client.get('/?token=s3cret', headers=host)
        answers['right'] = first.status
        answers['cookie'] = first.cookies.get('caregiver_token')
        answers['later'] = (await client.get('/api/state', headers=host)).status
        client.session.cookie_jar.clear()
        answers['bearer'] = (await client.get('/api/state', headers={
            **host, 'Authorization': 'Bearer s3cret'})).status
        answers['no_cookie'] = (await client.get('/api/state', headers=host)).status
        return answers
    answers = serve(checks, host='192.0.2.7', token='s3cret')
    assert answers['none'] == answers['wrong'] == answers['post'] == 401
    assert answers['right'] == 200 and answers['cookie'] is not None
    assert answers['cookie']['httponly'] and answers['cookie']['samesite'] == 'Strict'
    assert answers['later'] == 200 and answers['bearer'] == 200
    assert answers['no_cookie'] == 401


def test_security_headers_and_no_inline_script():
    """The page forbids inline scripts and framing; its script builds text, not markup."""
    async def checks(client, port):
        headers = {'Host': f'127.0.0.1:{port}'}
        page = await client.get('/', headers=headers)
        script = await client.get('/app.js', headers=headers)
        return page.headers, await page.text(), await script.text()
    headers, page, script = serve(checks)
    assert "script-src 'self'" in headers['Content-Security-Policy']
    assert headers['X-Frame-Options'] == 'DENY'
    assert '<script>' not in page and 'innerHTML' not in script
    assert 'textContent' in script


def test_hub_keeps_the_episode_and_pushes_changes():
    """A new episode clears the request; lines, requests and people reach every listener."""
    hub = Hub()
    events = asyncio.Queue()
    hub.listeners.add(events)
    hub.apply('state', 'failed')
    hub.apply('transcript', 'old line')
    hub.apply('request', ('Please move 0.10 m to your left.', 'r0'))
    hub.apply('state', 'planning')
    assert hub.episode['transcript'] == ['old line'] and hub.episode['request'] == ''
    assert hub.episode['state'] == 'planning'
    hub.apply('transcript', 'Request 1: <b>move</b>')
    hub.apply('request', ('Please move 0.29 m closer to me.', 'r1'))
    hub.apply('people', {'current_user': 'ann', 'people': []})
    sent = []
    while not events.empty():
        sent.append(events.get_nowait())
    assert ('line', json.dumps('Request 1: <b>move</b>')) in sent
    assert json.loads(sent[-2][1])['request'] == 'Please move 0.29 m closer to me.'
    assert sent[-1][0] == 'people'
    with pytest.raises(ValueError):
        hub.apply('colour', 'red')


def test_edit_records_from_the_page():
    """The page's edits become validated records; nonsense is refused with the reason."""
    record = edit_record({'action': 'set', 'who': 'nurse Ann', 'body_part': 'head',
                          'dimension': 'x', 'relation': '>', 'value': 0.9}, 'ann')
    assert record.constraint.describe() == 'head.x > 0.900 m' and record.who == 'nurse Ann'
    assert edit_record({'action': 'reset', 'who': 'Ann'}, 'ann').constraint is None
    for body, user, reason in (
            ({'action': 'set', 'who': 'A', 'body_part': 'head', 'dimension': 'x',
              'relation': '>', 'value': 9.0}, 'ann', 'from the base'),
            ({'action': 'reset', 'who': ' '}, 'ann', 'who made the change'),
            ({'action': 'reset', 'who': 'A'}, '../etc', 'not a user id'),
            ({'action': 'delete', 'who': 'A', 'body_part': 'nose', 'dimension': 'x',
              'relation': '>'}, 'ann', 'nose')):
        with pytest.raises((RecordError, ValueError), match=reason):
            edit_record(body, user)


def png(width=4, height=3):
    """Return a small, whole PNG."""
    from PIL import Image
    data = io.BytesIO()
    Image.new('RGB', (width, height), (200, 30, 40)).save(data, format='PNG')
    return data.getvalue()


def scenes_with_ann(tmp_path):
    """Return Scenes trusting tmp_path/arm_sim_snapshot.png, with a picture of ann kept."""
    source = tmp_path / 'arm_sim_snapshot.png'
    source.write_bytes(png())
    scenes = Scenes(tmp_path / 'scenes', source)
    assert scenes.keep('ann', str(source)) == scenes.version('ann')
    return scenes, source


def test_a_scene_is_taken_only_from_the_trusted_snapshot_file(tmp_path):
    """The path an answer names must be the configured one, and a whole PNG; ids are ids."""
    scenes, source = scenes_with_ann(tmp_path)
    assert scenes.read('ann') == png() and set(scenes.versions()) == {'ann'}
    assert (os.stat(tmp_path / 'scenes' / 'ann.png').st_mode & 0o777) == 0o600
    secret = tmp_path / 'secret.png'
    secret.write_bytes(png(5, 5))
    with pytest.raises(SceneError, match='not taken'):
        scenes.keep('bob', str(secret))  # an answer naming another file
    with pytest.raises(SceneError, match='not taken'):
        scenes.keep('bob', str(source) + '/../secret.png')
    with pytest.raises(RecordError, match='not a user id'):
        scenes.keep('../bob', str(source))
    source.write_bytes(png()[:-12])  # half written
    with pytest.raises(SceneError, match='not a whole PNG'):
        scenes.keep('bob', str(source))
    source.unlink()
    source.symlink_to(secret)  # a link planted in place of the snapshot is not followed
    with pytest.raises(OSError):
        scenes.keep('bob', str(source))
    assert scenes.read('bob') is None and scenes.version('bob') is None
    (tmp_path / 'scenes' / 'eve.png').symlink_to(secret)
    assert scenes.read('eve') is None and 'eve' not in scenes.versions()
    assert scenes.read('../secret') is None and scenes.read('') is None


def test_the_scene_picture_is_served_with_the_page_rules(tmp_path):
    """200 image/png for a user with a picture; 404 without; Host and token rules hold."""
    scenes, _ = scenes_with_ann(tmp_path)
    (tmp_path / 'scenes' / 'eve.png').symlink_to(tmp_path / 'arm_sim_snapshot.png')

    async def checks(client, port):
        host = {'Host': f'127.0.0.1:{port}'}
        answers = {}
        for name, path in (('ann', '/api/users/ann/scene.png?v=1'),
                           ('bob', '/api/users/bob/scene.png'),
                           ('link', '/api/users/eve/scene.png'),
                           ('dots', '/api/users/..%2Fsecret/scene.png'),
                           ('markup', '/api/users/%3Cimg%20src%3Dx%3E/scene.png')):
            response = await client.get(path, headers=host)
            answers[name] = (response.status, response.content_type, await response.read(),
                             response.headers)
        evil = await client.get('/api/users/ann/scene.png', headers={
            'Host': f'evil.example:{port}'})
        answers['evil'] = evil.status
        return answers
    answers = serve(checks, scenes=scenes)
    status, content_type, body, headers = answers['ann']
    assert (status, content_type, body) == (200, 'image/png', png())
    assert "img-src 'self'" in headers['Content-Security-Policy']
    assert headers['X-Content-Type-Options'] == 'nosniff'
    for name in ('bob', 'link', 'dots', 'markup'):
        status, content_type, body, _ = answers[name]
        assert status == 404 and content_type == 'text/plain', name
        assert b'<img' not in body
    assert answers['evil'] == 421
    assert serve(lambda client, port: _status(client, port, '/api/users/ann/scene.png')) == 404

    async def with_token(client, port):
        host = {'Host': f'192.0.2.7:{port}'}
        none = (await client.get('/api/users/ann/scene.png', headers=host)).status
        given = await client.get('/api/users/ann/scene.png?token=s3cret', headers=host)
        return none, given.status, await given.read()
    assert serve(with_token, host='192.0.2.7', token='s3cret', scenes=scenes) == (
        401, 200, png())


async def _status(client, port, path):
    return (await client.get(path, headers={'Host': f'127.0.0.1:{port}'})).status


def test_the_hub_pushes_a_new_scene():
    """A new picture reaches every listener and the snapshot a page opens with."""
    hub = Hub()
    events = asyncio.Queue()
    hub.listeners.add(events)
    hub.apply('scene', ('ann', 17))
    assert hub.snapshot()['scenes'] == {'ann': 17}
    assert events.get_nowait() == ('scene', json.dumps({'user_id': 'ann', 'version': 17}))
