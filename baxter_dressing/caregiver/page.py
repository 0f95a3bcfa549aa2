# SPDX-License-Identifier: Apache-2.0
"""
The caregiver page: HTML, its script and its style, served by baxter_dressing.caregiver.web.

The script builds everything it shows with ``textContent`` (never ``innerHTML``), so a
user id, a sentence or a caregiver's name with markup in it is shown as text. A person with
a last scene picture gets an ``img`` of ``/api/users/<id>/scene.png`` (the id encoded with
``encodeURIComponent``, the picture's version in the query so a new one is fetched). The stop
button sits in a bar that stays on screen at every width; below 800 px the two columns
stack.
"""

from html import escape

_HTML = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="csrf-token" content="{csrf}">
<title>Dressing robot: caregiver</title>
<link rel="stylesheet" href="/style.css">
<script src="/app.js" defer></script>
</head>
<body>
<header id="bar">
  <button id="stop" type="button" aria-label="Stop the robot">STOP</button>
  <div id="now"><span class="label">state</span> <strong id="state">connecting</strong>
    <span id="link" class="badge">offline</span></div>
  <button id="start" type="button">Start an episode</button>
</header>
<p id="notice" role="status" aria-live="polite"></p>
<main>
  <section id="episode" aria-labelledby="episode-title">
    <h2 id="episode-title">The episode now</h2>
    <div class="request-box"><span class="label" id="request-label">the robot asks</span>
      <p id="request" aria-live="assertive"></p></div>
    <dl class="figures">
      <dt>arm-body distance (last motion)</dt><dd id="distance">-</dd>
      <dt>gripper to head (now)</dt><dd id="gripper">-</dd>
      <dt>last episode</dt><dd id="report">-</dd>
    </dl>
    <h3>Transcript</h3>
    <ol id="transcript"></ol>
  </section>
  <section id="people" aria-labelledby="people-title">
    <h2 id="people-title">The people</h2>
    <label class="who">Your name (kept with every change)
      <input id="who" type="text" maxlength="64" autocomplete="name"></label>
    <div id="users"></div>
  </section>
</main>
</body>
</html>
"""


def html(csrf_token):
    """Return the page with its CSRF token in a meta tag."""
    return _HTML.format(csrf=html_escape(csrf_token))


def html_escape(text):
    """Return ``text`` escaped for HTML text and attribute values."""
    return escape(str(text), quote=True)


SCRIPT = r"""
'use strict';
const csrf = document.querySelector('meta[name="csrf-token"]').content;
const $ = (id) => document.getElementById(id);
const PARTS = ['head', 'torso', 'left_arm', 'right_arm'];
const DIMENSIONS = ['x', 'y', 'z', 'yaw'];
let scenes = {};  // user id -> version of their last scene picture
let shownPeople = null;

function el(tag, text, cls) {
  const node = document.createElement(tag);
  if (text !== undefined && text !== null) node.textContent = String(text);
  if (cls) node.className = cls;
  return node;
}

function notice(text, bad) {
  const box = $('notice');
  box.textContent = text;
  box.className = bad ? 'bad' : 'good';
}

async function post(path, body) {
  const response = await fetch(path, {
    method: 'POST', credentials: 'same-origin',
    headers: {'Content-Type': 'application/json', 'X-CSRF-Token': csrf},
    body: JSON.stringify(body || {})});
  const text = await response.text();
  let data = null;
  try { data = JSON.parse(text); } catch (error) { data = {message: text}; }
  return {ok: response.ok, data: data};
}

function metres(value) {
  return value === null || value === undefined ? '-' : Number(value).toFixed(3) + ' m';
}

function showEpisode(episode) {
  $('state').textContent = episode.state;
  document.body.dataset.state = episode.state;
  $('request').textContent = episode.request || '';
  $('request-label').textContent = episode.state === 'requesting' ? 'the robot asks'
      : 'the last request';
  $('distance').textContent = metres(episode.distance);
  $('gripper').textContent = metres(episode.gripper_to_head);
  const report = episode.report;
  $('report').textContent = report ? (report.success ? 'dressed' : 'not dressed: ' +
      report.reason) + ', ' + Number(report.duration).toFixed(1) + ' s, ' +
      report.interactions + ' requests' : '-';
  if (episode.transcript) {
    const list = $('transcript');
    list.replaceChildren(...episode.transcript.map((line) => el('li', line)));
  }
}

function addLine(line) {
  const list = $('transcript');
  list.appendChild(el('li', line));
  list.lastChild.scrollIntoView({block: 'nearest'});
}

function when(seconds) {
  return new Date(seconds * 1000).toISOString().replace('T', ' ').slice(0, 16);
}

function constraintText(c) {
  const unit = c.dimension === 'yaw' ? ' rad' : ' m';
  return c.body_part + '.' + c.dimension + ' ' + c.relation + ' ' +
      Number(c.value).toFixed(3) + unit;
}

async function edit(user, body) {
  const who = $('who').value.trim();
  if (!who) { notice('Write your name first: every change is kept with it.', true); return; }
  localStorage.setItem('caregiver-name', who);
  body.who = who;
  const result = await post('/api/users/' + encodeURIComponent(user) + '/edit', body);
  notice(result.data.message || (result.ok ? 'done' : 'refused'), !result.ok);
}

function select(name, options) {
  const node = el('select');
  node.name = name;
  options.forEach((option) => node.appendChild(el('option', option)));
  return node;
}

function personCard(person, current) {
  const card = el('article', null, 'person');
  card.dataset.user = person.user_id;
  const title = el('h3', person.user_id);
  if (person.user_id === current) title.appendChild(el('span', 'being dressed', 'badge'));
  card.appendChild(title);
  if (scenes[person.user_id] !== undefined) {
    const picture = el('img', null, 'scene');
    picture.src = '/api/users/' + encodeURIComponent(person.user_id) + '/scene.png?v=' +
        encodeURIComponent(scenes[person.user_id]);
    picture.alt = 'The last scene of ' + person.user_id;
    picture.width = 640; picture.height = 480;
    card.appendChild(picture);
  }
  const table = el('table', null, 'constraints');
  const head = el('tr');
  ['constraint', 'confidence', 'N_s', 'N_f', ''].forEach((h) => head.appendChild(el('th', h)));
  table.appendChild(head);
  person.constraints.forEach((c) => {
    const row = el('tr');
    row.appendChild(el('td', constraintText(c)));
    row.appendChild(el('td', Number(c.confidence).toFixed(2)));
    row.appendChild(el('td', c.n_satisfied));
    row.appendChild(el('td', c.n_failed));
    const cell = el('td');
    const remove = el('button', 'delete', 'small');
    remove.type = 'button';
    remove.addEventListener('click', () => edit(person.user_id, {
      action: 'delete', body_part: c.body_part, dimension: c.dimension,
      relation: c.relation}));
    cell.appendChild(remove);
    row.appendChild(cell);
    table.appendChild(row);
  });
  if (!person.constraints.length) {
    const row = el('tr');
    const cell = el('td', 'no constraints known');
    cell.colSpan = 5;
    row.appendChild(cell);
    table.appendChild(row);
  }
  card.appendChild(table);
  const form = el('form', null, 'known');
  form.appendChild(el('span', 'A limit you know of:', 'label'));
  const part = select('body_part', PARTS);
  const dimension = select('dimension', DIMENSIONS);
  const relation = select('relation', ['>', '<']);
  const value = el('input');
  value.name = 'value'; value.type = 'number'; value.step = '0.01'; value.required = true;
  value.placeholder = '0.90';
  const set = el('button', 'set', 'small');
  set.type = 'submit';
  [part, dimension, relation, value, set].forEach((node) => form.appendChild(node));
  form.addEventListener('submit', (event) => {
    event.preventDefault();
    edit(person.user_id, {action: 'set', body_part: part.value, dimension: dimension.value,
                          relation: relation.value, value: Number(value.value)});
  });
  card.appendChild(form);
  const reset = el('button', 'forget every constraint', 'small warn');
  reset.type = 'button';
  reset.addEventListener('click', () => {
    if (window.confirm('Forget every constraint of ' + person.user_id + '?')) {
      edit(person.user_id, {action: 'reset'});
    }
  });
  card.appendChild(reset);
  const history = el('details');
  history.appendChild(el('summary', 'history: ' + person.episodes.length + ' episodes, ' +
                                    person.edits.length + ' changes'));
  const items = el('ul', null, 'history');
  person.episodes.slice().reverse().forEach((e) => items.appendChild(el('li',
      when(e.recorded) + ' ' + e.template + ': ' + e.outcome + ', ' +
      e.interactions + ' requests, ' + Number(e.duration).toFixed(1) + ' s')));
  person.edits.slice().reverse().forEach((e) => items.appendChild(el('li',
      when(e.recorded) + ' ' + e.who + ': ' + e.action + ' ' + e.detail, 'edit')));
  history.appendChild(items);
  card.appendChild(history);
  return card;
}

function showPeople(data) {
  shownPeople = data;
  const users = $('users');
  const open = new Set(Array.from(users.querySelectorAll('details[open]'))
      .map((node) => node.closest('.person').dataset.user));
  users.replaceChildren(...data.people.map((person) => personCard(person, data.current_user)));
  users.querySelectorAll('.person').forEach((card) => {
    if (open.has(card.dataset.user)) card.querySelector('details').open = true;
  });
  if (!data.people.length) users.appendChild(el('p', 'Nobody in the knowledge base yet.'));
}

function connect() {
  const source = new EventSource('/events');
  source.addEventListener('open', () => { $('link').textContent = 'live'; });
  source.addEventListener('error', () => { $('link').textContent = 'offline'; });
  source.addEventListener('snapshot', (event) => {
    const data = JSON.parse(event.data);
    scenes = data.scenes || {};
    showEpisode(data.episode);
    showPeople(data.people);
  });
  source.addEventListener('scene', (event) => {
    const data = JSON.parse(event.data);
    scenes[data.user_id] = data.version;
    if (shownPeople) showPeople(shownPeople);
  });
  source.addEventListener('episode', (event) => showEpisode(JSON.parse(event.data)));
  source.addEventListener('line', (event) => addLine(JSON.parse(event.data)));
  source.addEventListener('people', (event) => showPeople(JSON.parse(event.data)));
}

document.addEventListener('DOMContentLoaded', () => {
  $('who').value = localStorage.getItem('caregiver-name') || '';
  $('stop').addEventListener('click', async () => {
    const result = await post('/api/stop');
    notice(result.data.message || 'stop sent', !result.ok || !result.data.success);
  });
  $('start').addEventListener('click', async () => {
    const result = await post('/api/start');
    notice(result.data.message || 'start sent', !result.ok || !result.data.success);
  });
  connect();
});
"""

STYLE = """
* { box-sizing: border-box; }
body { margin: 0; font: 16px/1.4 system-ui, sans-serif; color: #1b1b1b; background: #f4f4f1; }
#bar { position: sticky; top: 0; z-index: 10; display: flex; gap: 12px; align-items: center;
  justify-content: space-between; padding: 10px 14px; background: #fff;
  border-bottom: 1px solid #ccc; flex-wrap: wrap; }
#stop { background: #c8102e; color: #fff; font-size: 22px; font-weight: 700;
  border: 0; border-radius: 8px; padding: 12px 28px; min-width: 140px; cursor: pointer; }
#stop:focus { outline: 4px solid #000; }
#start { background: #1d6f42; color: #fff; border: 0; border-radius: 8px;
  padding: 10px 18px; font-size: 16px; cursor: pointer; }
#now { flex: 1; min-width: 150px; font-size: 18px; }
.label { color: #555; font-size: 13px; text-transform: uppercase; letter-spacing: .04em; }
.badge { display: inline-block; margin-left: 8px; padding: 1px 8px; border-radius: 10px;
  background: #e3e3de; font-size: 12px; vertical-align: middle; }
#notice { margin: 0; padding: 0 14px; min-height: 1.6em; }
#notice.bad { color: #a00; } #notice.good { color: #1d6f42; }
main { display: grid; grid-template-columns: 1fr 1fr; gap: 14px; padding: 14px; }
section { background: #fff; border: 1px solid #ddd; border-radius: 8px; padding: 12px 14px;
  min-width: 0; }
h2 { margin: 0 0 10px; font-size: 20px; } h3 { margin: 14px 0 6px; font-size: 16px; }
.request-box { background: #fff7d6; border-radius: 6px; padding: 8px 10px; }
#request { margin: 4px 0 0; font-size: 22px; min-height: 1.4em; }
.figures { display: grid; grid-template-columns: auto 1fr; gap: 4px 12px; }
.figures dt { color: #555; } .figures dd { margin: 0; font-variant-numeric: tabular-nums; }
#transcript { max-height: 45vh; overflow-y: auto; margin: 0; padding-left: 2.2em;
  font-family: ui-monospace, monospace; font-size: 14px; }
.person { border-top: 1px solid #ddd; padding-top: 6px; }
.person img.scene { display: block; width: 100%; max-width: 360px; height: auto;
  border-radius: 6px; border: 1px solid #ddd; margin: 4px 0 8px; }
table.constraints { border-collapse: collapse; width: 100%; font-size: 14px; }
table.constraints th, table.constraints td { text-align: left; padding: 3px 6px;
  border-bottom: 1px solid #eee; }
form.known { display: flex; flex-wrap: wrap; gap: 6px; align-items: center; margin: 8px 0; }
form.known input { width: 6em; }
button.small { padding: 4px 10px; border-radius: 6px; border: 1px solid #888;
  background: #f7f7f7; cursor: pointer; }
button.warn { border-color: #a00; color: #a00; }
.who { display: block; margin-bottom: 8px; } .who input { display: block; width: 100%;
  max-width: 320px; padding: 6px; font-size: 16px; }
.history { font-size: 13px; padding-left: 1.2em; } .history .edit { color: #5a3d8a; }
@media (max-width: 800px) {
  main { grid-template-columns: 1fr; padding: 8px; }
  #stop { flex: 1 0 100%; font-size: 26px; padding: 14px; }
  #request { font-size: 20px; }
}
"""
