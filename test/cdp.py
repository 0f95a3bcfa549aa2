# SPDX-License-Identifier: Apache-2.0
"""Headless Chromium (Debian's chromium) driven over the DevTools protocol with aiohttp."""

import asyncio
import base64
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time

import aiohttp


def chromium_path():
    """Return the chromium executable, or None when it is not installed."""
    return shutil.which('chromium') or shutil.which('chromium-browser')


class Browser:
    """One headless Chromium with one page, driven synchronously from a test."""

    def __init__(self, width=1280, height=900, timeout=30.0):
        """Start Chromium on a private profile and attach to its first page."""
        self.profile = tempfile.mkdtemp(prefix='cdp-')
        args = [chromium_path(), '--headless=new', '--disable-gpu', '--no-first-run',
                '--no-default-browser-check', '--disable-extensions',
                '--disable-background-networking', '--disable-dev-shm-usage',
                '--remote-debugging-port=0', f'--user-data-dir={self.profile}',
                f'--window-size={width},{height}', 'about:blank']
        if os.geteuid() == 0:
            args.insert(1, '--no-sandbox')  # Chromium refuses root without it
        self.process = subprocess.Popen(args, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.PIPE, start_new_session=True)
        self.loop = asyncio.new_event_loop()
        self.ids = iter(range(1, 1 << 30))
        self.session = None
        self.socket = None
        try:
            endpoint = self._endpoint(timeout)
            self.loop.run_until_complete(self._attach(endpoint, timeout))
        except BaseException:
            self.close()
            raise

    def _endpoint(self, timeout):
        deadline = time.monotonic() + timeout
        seen = b''
        while time.monotonic() < deadline:
            line = self.process.stderr.readline()
            if not line:
                if self.process.poll() is not None:
                    break
                continue
            seen += line
            match = re.search(rb'DevTools listening on ws://([^/]+)/', line)
            if match:
                return match.group(1).decode()
        raise RuntimeError(f'chromium did not start: {seen.decode(errors="replace")[-2000:]}')

    async def _attach(self, endpoint, timeout):
        self.session = aiohttp.ClientSession()
        async with self.session.get(f'http://{endpoint}/json/list') as response:
            targets = await response.json(content_type=None)
        page = next(target for target in targets if target['type'] == 'page')
        self.socket = await self.session.ws_connect(page['webSocketDebuggerUrl'],
                                                    max_msg_size=0, timeout=timeout)

    async def _send(self, method, params, timeout):
        identifier = next(self.ids)
        await self.socket.send_str(json.dumps({'id': identifier, 'method': method,
                                               'params': params}))
        deadline = time.monotonic() + timeout
        while True:
            message = await self.socket.receive(timeout=max(0.01, deadline - time.monotonic()))
            if message.type != aiohttp.WSMsgType.TEXT:
                raise RuntimeError(f'DevTools connection closed: {message.type}')
            data = json.loads(message.data)
            if data.get('id') == identifier:
                if 'error' in data:
                    raise RuntimeError(f'{method}: {data["error"]}')
                return data.get('result', {})

    def call(self, method, timeout=30.0, **params):
        """Send one DevTools command; return its result."""
        return self.loop.run_until_complete(self._send(method, params, timeout))

    def evaluate(self, expression, timeout=30.0):
        """Return the value of a JavaScript expression in the page (promises awaited)."""
        result = self.call('Runtime.evaluate', timeout, expression=expression,
                           returnByValue=True, awaitPromise=True)
        if 'exceptionDetails' in result:
            raise RuntimeError(f'{expression[:80]}: {result["exceptionDetails"]}')
        return result['result'].get('value')

    def navigate(self, url, ready='document.readyState === "complete"', timeout=20.0):
        """Load ``url`` and wait until ``ready`` is true in the page."""
        self.call('Page.navigate', url=url)
        if not self.wait_for(ready, timeout):
            raise RuntimeError(f'{url} did not become ready ({ready})')

    def wait_for(self, expression, timeout=10.0, period=0.05):
        """Poll a JavaScript expression until it is truthy; return whether it became so."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                if self.evaluate(expression):
                    return True
            except RuntimeError:
                pass  # the page is between documents
            time.sleep(period)
        return False

    def resize(self, width, height, mobile=False):
        """Make the page ``width`` x ``height`` CSS pixels (a phone with ``mobile``)."""
        self.call('Emulation.setDeviceMetricsOverride', width=width, height=height,
                  deviceScaleFactor=1, mobile=mobile)

    def screenshot(self, path):
        """Write a PNG of what the page shows now."""
        data = self.call('Page.captureScreenshot', format='png')['data']
        with open(path, 'wb') as target:
            target.write(base64.b64decode(data))

    def close(self):
        """Close the connection and end Chromium's process group."""
        try:
            if self.socket is not None:
                self.loop.run_until_complete(self.socket.close())
            if self.session is not None:
                self.loop.run_until_complete(self.session.close())
        finally:
            self.loop.close()
            if self.process.poll() is None:
                os.killpg(self.process.pid, signal.SIGTERM)
                try:
                    self.process.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    os.killpg(self.process.pid, signal.SIGKILL)
                    self.process.wait()
            shutil.rmtree(self.profile, ignore_errors=True)
