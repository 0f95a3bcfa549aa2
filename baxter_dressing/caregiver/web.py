# SPDX-License-Identifier: Apache-2.0
"""
The caregiver's web page on aiohttp: what the robot does now, the people it knows, a stop.

No rclpy here. ``make_app`` builds the aiohttp application around a ``Hub`` (the live
state, pushed to every open page as server-sent events) and a ``backend`` with three
coroutines, ``stop()``, ``start()`` and ``edit(record)``, that the caregiver_web node
provides; with ``scenes`` (baxter_dressing.caregiver.scenes) it serves each person's last
scene picture at ``/api/users/<user_id>/scene.png`` (404 when there is none). ``WebServer``
runs the application on its own event loop in a thread.

The security rules, in the order the middleware applies them:

- a request whose Host header is not one this server answers to (DNS rebinding) gets 421;
- when a token is set (it must be when bound to anything but 127.0.0.1, ::1 or
  localhost), a request without it (``?token=`` once, then an HttpOnly SameSite=Strict
  cookie, or ``Authorization: Bearer``) gets 401;
- a state-changing request (POST) without the page's CSRF token in ``X-CSRF-Token``, or
  from another origin, gets 403;
- unknown paths get 404 and every error is plain text; the page builds every piece of
  data it shows with ``textContent``, never as markup, and a Content-Security-Policy
  forbids inline scripts.
"""

import asyncio
import hmac
from html import escape
import json
import secrets
import socket
import threading

from aiohttp import web
from baxter_dressing.caregiver import page
from baxter_dressing.core.constraints import Constraint
from baxter_dressing.core.records import (
    CaregiverEditRecord, check_user_id, decode, encode, RecordError)

LOOPBACK_NAMES = ('127.0.0.1', '::1', 'localhost')
TOKEN_COOKIE = 'caregiver_token'
MAX_TRANSCRIPT = 500
MAX_BODY_BYTES = 16 * 1024
SECURITY_HEADERS = {
    'Content-Security-Policy': "default-src 'none'; script-src 'self'; style-src 'self'; "
                               "connect-src 'self'; img-src 'self'; base-uri 'none'; "
                               "form-action 'none'; frame-ancestors 'none'",
    'X-Content-Type-Options': 'nosniff',
    'X-Frame-Options': 'DENY',
    'Referrer-Policy': 'no-referrer',
    'Cache-Control': 'no-store',
}
EDIT_ACTIONS = ('set', 'delete', 'reset')
FINAL_STATES = ('idle', 'succeeded', 'failed')


def is_loopback(host):
    """Return True for the addresses that need no token: 127.0.0.1, ::1, localhost."""
    return host in LOOPBACK_NAMES


def served_hosts(host, port, names=()):
    """
    Return the Host header values this server answers to.

    ``host:port`` always; for a loopback address also 127.0.0.1, localhost and [::1] at the
    port; ``names`` adds host names (a machine's name when bound elsewhere), each at the
    port. Anything else is a page of another site reaching this one (DNS rebinding).
    """
    hosts = {_with_port(host, port)}
    if is_loopback(host):
        hosts |= {_with_port(name, port) for name in LOOPBACK_NAMES}
    hosts |= {_with_port(name, port) for name in names if name}
    return hosts


def _with_port(host, port):
    host = f'[{host}]' if ':' in host and not host.startswith('[') else host
    return f'{host}:{port}'.lower()


class Hub:
    """The live state the page shows, and the pages listening for changes (event loop only)."""

    def __init__(self):
        """Start with an idle robot and nobody known."""
        self.episode = {'state': 'unknown', 'transcript': [], 'request': '',
                        'request_id': '', 'distance': None, 'gripper_to_head': None,
                        'report': None}
        self.people = {'current_user': '', 'people': []}
        self.scenes = {}  # user id -> version of their last scene picture
        self.listeners = set()

    def snapshot(self):
        """Return everything the page shows, JSON-ready."""
        return {'episode': self.episode, 'people': self.people, 'scenes': self.scenes}

    def apply(self, kind, data):
        """Take one change (from the node) and push it to every page."""
        episode = self.episode
        if kind == 'state':
            # The transcript runs on across episodes (its lines and the state come on two
            # topics, in no fixed order, so a state change cannot say which line is first).
            if data not in FINAL_STATES and episode['state'] in FINAL_STATES + ('unknown',):
                episode['request'], episode['request_id'] = '', ''  # a new episode
                episode['distance'], episode['report'] = None, None
            episode['state'] = data
        elif kind == 'transcript':
            episode['transcript'] = (episode['transcript'] + [data])[-MAX_TRANSCRIPT:]
            self._send('line', data)
            return
        elif kind == 'request':
            episode['request'], episode['request_id'] = data
        elif kind in ('distance', 'gripper_to_head', 'report'):
            episode[kind] = data
        elif kind == 'people':
            self.people = data
            self._send('people', data)
            return
        elif kind == 'scene':
            user_id, version = data
            self.scenes[user_id] = version
            self._send('scene', {'user_id': user_id, 'version': version})
            return
        else:
            raise ValueError(f'unknown change {kind!r}')
        self._send('episode', {key: value for key, value in episode.items()
                               if key != 'transcript'})

    def _send(self, event, data):
        text = json.dumps(data, allow_nan=False)
        for queue in list(self.listeners):
            if queue.qsize() > 1000:  # a page that stopped reading: let it go
                self.listeners.discard(queue)
                queue.put_nowait(None)
            else:
                queue.put_nowait((event, text))


def _error(status, text):
    """
    Return a plain-text error response (never markup, whatever ``text`` holds).

    The text is HTML-escaped as well, so even a client that ignores the content type and
    ``nosniff`` renders an id with markup in it as text.
    """
    return web.Response(status=status, text=escape(text, quote=True),
                        content_type='text/plain', charset='utf-8')


def make_app(hub, backend, host, port, token='', host_names=(), csrf_token=None,
             scenes=None):
    """
    Return the aiohttp Application of the caregiver page.

    ``token`` is required of every request when set; ``csrf_token`` (random when None) of
    every POST. ``scenes`` (a Scenes, or None for no pictures) gives each person's last
    scene picture.
    """
    if not token and not is_loopback(host):
        raise ValueError(f'bound to {host}, which is not localhost: a token is required')
    hosts = served_hosts(host, port, host_names)
    origins = {f'http://{name}' for name in hosts}
    csrf = csrf_token or secrets.token_urlsafe(32)

    def token_given(request):
        given = (request.query.get('token') or request.cookies.get(TOKEN_COOKIE)
                 or request.headers.get('Authorization', '').removeprefix('Bearer ').strip())
        return hmac.compare_digest(given.encode(), token.encode())

    @web.middleware
    async def guard(request, handler):
        if request.headers.get('Host', '').lower() not in hosts:
            return _error(421, 'this server does not answer to that Host header')
        if token and not token_given(request):
            return _error(401, 'a token is required: open the address with ?token=...')
        if request.method not in ('GET', 'HEAD', 'OPTIONS'):
            origin = request.headers.get('Origin')
            if origin is not None and origin.lower() not in origins:
                return _error(403, 'cross-origin request refused')
            given = request.headers.get('X-CSRF-Token', '')
            if not hmac.compare_digest(given.encode(), csrf.encode()):
                return _error(403, 'missing or wrong CSRF token: reload the page')
        try:
            response = await handler(request)
        except web.HTTPException as error:
            response = _error(error.status, error.reason)
        for name, value in SECURITY_HEADERS.items():
            response.headers.setdefault(name, value)
        if token and request.query.get('token'):
            response.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite='Strict')
        return response

    async def index(request):
        return web.Response(text=page.html(csrf), content_type='text/html', charset='utf-8')

    async def script(request):
        return web.Response(text=page.SCRIPT, content_type='application/javascript',
                            charset='utf-8')

    async def style(request):
        return web.Response(text=page.STYLE, content_type='text/css', charset='utf-8')

    async def state(request):
        return web.json_response(hub.snapshot())

    async def events(request):
        response = web.StreamResponse(headers={'Content-Type': 'text/event-stream',
                                               'Cache-Control': 'no-store'})
        for name, value in SECURITY_HEADERS.items():
            response.headers.setdefault(name, value)
        await response.prepare(request)
        queue = asyncio.Queue()
        hub.listeners.add(queue)
        try:
            await _event(response, 'snapshot', json.dumps(hub.snapshot()))
            while True:
                try:
                    item = await asyncio.wait_for(queue.get(), 15.0)
                except asyncio.TimeoutError:
                    await response.write(b': keep-alive\n\n')
                    continue
                if item is None:
                    break
                await _event(response, *item)
        except (ConnectionResetError, asyncio.CancelledError):
            pass
        finally:
            hub.listeners.discard(queue)
        return response

    async def scene(request):
        data = scenes.read(request.match_info['user_id']) if scenes is not None else None
        if data is None:
            return _error(404, 'no scene picture of this person')
        return web.Response(body=data, content_type='image/png')

    async def stop(request):
        return web.json_response(await backend.stop())

    async def start(request):
        return web.json_response(await backend.start())

    async def edit(request):
        try:
            body = await request.json()
            record = edit_record(body, request.match_info['user_id'])
        except (ValueError, RecordError, TypeError, KeyError) as error:
            return _error(400, f'not a caregiver edit: {str(error)[:300]}')
        result = await backend.edit(record)
        return web.json_response({'success': result.success, 'message': result.message},
                                 status=200 if result.success else 409)

    app = web.Application(middlewares=[guard], client_max_size=MAX_BODY_BYTES)
    app.router.add_get('/', index)
    app.router.add_get('/app.js', script)
    app.router.add_get('/style.css', style)
    app.router.add_get('/api/state', state)
    app.router.add_get('/events', events)
    app.router.add_get('/api/users/{user_id}/scene.png', scene)
    app.router.add_post('/api/stop', stop)
    app.router.add_post('/api/start', start)
    app.router.add_post('/api/users/{user_id}/edit', edit)
    return app


async def _event(response, event, text):
    await response.write(f'event: {event}\ndata: {text}\n\n'.encode())


def edit_record(body, user_id):
    """
    Return the validated CaregiverEditRecord of a page's edit request; raise RecordError.

    ``body``: ``{"action": "set" | "delete" | "reset", "who": name, "body_part",
    "dimension", "relation", "value", "confidence"}`` (the constraint's fields for set and
    delete; ``confidence`` in (0, 1] counts as what the caregiver's knowledge is worth).
    """
    if not isinstance(body, dict):
        raise RecordError('expected a JSON object')
    check_user_id(user_id)
    action = body.get('action')
    if action not in EDIT_ACTIONS:
        raise RecordError(f'action must be one of {", ".join(EDIT_ACTIONS)}')
    constraint = None
    if action in ('set', 'delete'):
        value = body.get('value', 0.0) if action == 'set' else 0.0
        if isinstance(value, str):
            value = float(value)
        confidence = float(body.get('confidence', 1.0))
        if not 0.0 < confidence <= 1.0:
            raise RecordError('confidence must be in (0, 1]')
        constraint = Constraint(str(body.get('body_part')), str(body.get('dimension')),
                                str(body.get('relation')), float(value),
                                initial_confidence=confidence)
    record = CaregiverEditRecord(f'web-{secrets.token_hex(8)}', user_id, action,
                                 str(body.get('who', '')).strip(), constraint)
    return decode(encode(record), CaregiverEditRecord)


class WebServer:
    """An aiohttp application served on its own event loop in a daemon thread."""

    def __init__(self, host, port):
        """Prepare to serve on ``host``:``port`` (0: any free port)."""
        self.host, self.port = host, port
        self.loop = asyncio.new_event_loop()
        self.hub = Hub()
        self._runner = None
        self._thread = None

    def start(self, make):
        """Bind, serve ``make(hub, port)``'s app; return the port. OSError if it cannot bind."""
        family = socket.AF_INET6 if ':' in self.host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((self.host, self.port))
        except OSError:
            sock.close()
            raise
        self.port = sock.getsockname()[1]

        async def serve():
            self._runner = web.AppRunner(make(self.hub, self.port), access_log=None,
                                         handle_signals=False, shutdown_timeout=1.0)
            await self._runner.setup()
            await web.SockSite(self._runner, sock).start()
        self.loop.run_until_complete(serve())
        self._thread = threading.Thread(target=self.loop.run_forever, name='caregiver_web',
                                        daemon=True)
        self._thread.start()
        return self.port

    def post(self, kind, data):
        """Pass a change to the hub from any thread."""
        if not self.loop.is_closed():
            self.loop.call_soon_threadsafe(self.hub.apply, kind, data)

    def stop(self):
        """Close every connection and the loop (from any thread but the loop's)."""
        if self._thread is None:
            return
        for queue in list(self.hub.listeners):
            self.loop.call_soon_threadsafe(queue.put_nowait, None)
        future = asyncio.run_coroutine_threadsafe(self._runner.cleanup(), self.loop)
        try:
            future.result(timeout=3.0)
        except Exception:  # noqa: B902 (shutting down: nothing left to report to)
            pass
        self.loop.call_soon_threadsafe(self.loop.stop)
        self._thread.join(timeout=3.0)
        self._thread = None
