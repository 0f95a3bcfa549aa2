# SPDX-License-Identifier: Apache-2.0
"""What every node shares: parameters, QoS profiles, guarded callbacks, the main() pattern."""

import functools
import inspect
import os
import signal
import sys
import time

from baxter_dressing.storage.private_files import PRIVATE_UMASK
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMessage
from std_msgs.msg import Header

# Latched: a late subscriber gets the last message (constraints, episode report, screen).
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
# Reliable with a deep queue: evidence, requests, verdicts must not be dropped.
RELIABLE = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                      durability=DurabilityPolicy.VOLATILE,
                      reliability=ReliabilityPolicy.RELIABLE)
# Sensor streams as published: reliable, volatile, depth 5. A reliable publisher matches
# best-effort and reliable subscribers alike.
SENSOR = QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST,
                    durability=DurabilityPolicy.VOLATILE,
                    reliability=ReliabilityPolicy.RELIABLE)
# Sensor streams as subscribed: best effort, volatile, depth 5 (rclpy's
# qos_profile_sensor_data). It matches best-effort and reliable publishers alike, so a
# driver's camera or joint-state publisher connects whatever its reliability.
SENSOR_IN = QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST,
                       durability=DurabilityPolicy.VOLATILE,
                       reliability=ReliabilityPolicy.BEST_EFFORT)
# Supervision streams (/user/motion, /executive/heartbeat) as published: reliable and
# transient local with depth 1, which every subscriber's QoS matches; a fresh sample comes
# at a fixed rate, so a subscriber judges the sender's health by the age of the last one.
STREAM = LATCHED
# /clock as each node answers it on /dressing/alive: only the newest matters.
CLOCK_IN = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      durability=DurabilityPolicy.VOLATILE,
                      reliability=ReliabilityPolicy.BEST_EFFORT)
# Supervision streams as subscribed: best effort, volatile, depth 10 (matches any publisher;
# history is useless for a stream, freshness is the point).
STREAM_IN = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                       durability=DurabilityPolicy.VOLATILE,
                       reliability=ReliabilityPolicy.BEST_EFFORT)


def declare(node, name, default, description, read_only=True, low=None, high=None,
            choices=()):
    """
    Declare a parameter whose descriptor says what it is and what it may be; return it.

    A parameter is read at start-up and read-only, unless the node applies changes while it
    runs (``read_only=False``, with an on-set callback that validates them): ``ros2 param
    set`` never reports success for a change that does nothing. ``low`` and ``high`` give a
    number's range (FloatingPointRange or IntegerRange, which rclpy enforces on every set),
    ``choices`` a string's allowed values. A start-up value of the wrong type or outside
    these stops the node with the reason (StartupError).
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if not isinstance(default, bool) and (low is not None or high is not None):
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(low if low is not None else -2 ** 63),
                to_value=int(high if high is not None else 2 ** 63 - 1), step=0)]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(low if low is not None else -sys.float_info.max),
                to_value=float(high if high is not None else sys.float_info.max), step=0.0)]
    if choices:
        descriptor.additional_constraints = f'one of: {", ".join(choices)}'
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except ParameterException as error:
        raise StartupError(f'{node.get_name()} not started: parameter {name}: '
                           f'{str(error)[:300]}') from None
    if choices and value not in choices:
        raise StartupError(f'{node.get_name()} not started: parameter {name} is {value!r}, '
                           f'not one of {", ".join(choices)}')
    return value


class RateLimitedLog:
    """Log a repeated complaint at most once every ``period`` seconds, with a count."""

    def __init__(self, logger, period=2.0):
        """Wrap ``logger`` (a node's logger)."""
        self.logger = logger
        self.period = period
        self._last = {}
        self._suppressed = {}

    def warn(self, key, text, level='warning'):
        """Log ``text`` unless the same ``key`` was logged within the period."""
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self.period:
            extra = self._suppressed.pop(key, 0)
            suffix = f' ({extra} more like this suppressed)' if extra else ''
            self._emit(level, text + suffix)
            self._last[key] = now
        else:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1

    def _emit(self, level, text):
        # One call site per severity: rclpy's logger refuses (ValueError) a call site that
        # logs at a severity other than the one it first logged at.
        if level == 'error':
            self.logger.error(text)
        elif level == 'info':
            self.logger.info(text)
        else:
            self.logger.warning(text)

    def error(self, key, text):
        """Like ``warn``, at error level."""
        self.warn(key, text, 'error')


class StartupError(RuntimeError):
    """A node cannot start; the message says why and what to do. The process exits 2."""


ALIVE_TOPIC = '/dressing/alive'
DIAGNOSTICS_PERIOD = 1.0  # s of wall time between /diagnostics messages
WAKE_PERIOD = 0.1  # s of wall time: how soon a signal is noticed, whatever the clock does
ALIVE_RATE = 30.0  # Hz (ROS clock) of every node's liveness heartbeat


class GuardedNode(Node):
    """
    A Node whose every callback is guarded, and which says it is alive.

    A callback that raises is the last line of defence against an input nobody foresaw: the
    exception is logged (rate-limited, with its type, the topic and a running count), the
    node's ``on_callback_error`` runs (arm nodes halt there), and the node goes on. Without
    this, one bad message would end ``rclpy.spin`` and with it the process.

    Every node publishes std_msgs/Header on /dressing/alive at ALIVE_RATE (frame_id: its
    name), from its executor like every other callback, so a node that died or hangs goes
    silent there and the executive, which needs it, halts the arm. Under ``use_sim_time`` it
    answers every /clock message instead, with that clock: the world (arm_sim), which must
    not run ahead of the slowest node, then knows each node's clock as soon as the node has
    it, where a 30 Hz heartbeat told it up to a period late and held the world back (at a
    real-time factor of 5 it waited 40 % of the time).
    """

    def __init__(self, node_name, **kwargs):
        """Create the node; see rclpy.node.Node."""
        # Before Node.__init__: its time source subscribes to /clock through this class.
        self.received = {}  # topic -> messages received
        super().__init__(node_name, **kwargs)
        self.callback_failures = 0
        self.last_error = ''
        self._failures_reported = 0
        self._rates_from = (time.monotonic(), {})
        self._failure_log = RateLimitedLog(self.get_logger())
        self._diagnostics_publisher = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                            10)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._alive_publisher = self.create_publisher(Header, ALIVE_TOPIC, STREAM)
        if self.get_parameter('use_sim_time').value:
            self.create_subscription(ClockMessage, '/clock', self._echo_clock, CLOCK_IN)
        else:
            self.create_timer(1.0 / ALIVE_RATE, self._say_alive)
        # On the wall clock, whatever the node's clock: under use_sim_time a stopped /clock
        # stops every ROS-time timer, and the executor's wait would then never return to
        # let a Ctrl-C or SIGTERM through.
        self.create_timer(WAKE_PERIOD, _wake, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _echo_clock(self, message):
        self._alive_publisher.publish(Header(stamp=message.clock, frame_id=self.get_name()))

    def _say_alive(self):
        self._alive_publisher.publish(Header(stamp=self.get_clock().now().to_msg(),
                                             frame_id=self.get_name()))

    def on_callback_error(self, what, error):
        """Bring the node to its safe state after a callback failed (override)."""

    def on_shutdown(self):
        """Run while the node can still publish, before it is destroyed (override)."""

    def diagnostics(self):
        """Return (level, message, {key: value}) of the node's own health (override)."""
        return DiagnosticStatus.OK, 'running', {}

    def _publish_diagnostics(self):
        """Publish the node's health on /diagnostics: state, rates, rejections, errors."""
        level, message, values = self.diagnostics()
        now = time.monotonic()
        since, before = self._rates_from
        elapsed = max(1e-6, now - since)
        for topic, count in sorted(self.received.items()):
            values[f'{topic} (Hz)'] = f'{(count - before.get(topic, 0)) / elapsed:.1f}'
        self._rates_from = (now, dict(self.received))
        values['callback failures'] = str(self.callback_failures)
        if self.last_error:
            values['last error'] = self.last_error
            if self.callback_failures != self._failures_reported:
                level, message = DiagnosticStatus.ERROR, f'a callback failed: {self.last_error}'
        self._failures_reported = self.callback_failures
        status = DiagnosticStatus(level=level, name=f'baxter_dressing: {self.get_name()}',
                                  message=message[:200], hardware_id=self.get_name(),
                                  values=[KeyValue(key=key, value=str(value)[:200])
                                          for key, value in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_publisher.publish(array)

    def _guard(self, callback, what, on_failure=None):
        def failed(error, args):
            self.callback_failures += 1
            self.last_error = f'{what}: {type(error).__name__}: {str(error)[:120]}'
            try:
                self._failure_log.error(
                    what, f'{what}: {type(error).__name__}: {str(error)[:200]} (dropped; '
                          f'{self.callback_failures} callback failures so far)')
            except Exception as logging_error:  # noqa: B902 (never let the log kill the node)
                print(f'{self.get_name()}: {what} failed: {error!r}; logging it failed too: '
                      f'{logging_error!r}', file=sys.stderr, flush=True)
            try:
                self.on_callback_error(what, error)
            except Exception as second:  # noqa: B902
                self.get_logger().error(f'safe-state hook failed too: {second!r}')
            return on_failure(*args) if on_failure is not None else None

        if inspect.iscoroutinefunction(callback):
            # A coroutine callback (a service awaiting another service) stays one.
            @functools.wraps(callback)
            async def guarded_coroutine(*args):
                try:
                    return await callback(*args)
                except Exception as error:  # noqa: B902 (the last line of defence)
                    return failed(error, args)
            return guarded_coroutine

        @functools.wraps(callback)
        def guarded(*args):
            try:
                return callback(*args)
            except Exception as error:  # noqa: B902 (the last line of defence)
                return failed(error, args)
        return guarded

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        """Create a subscription whose callback is guarded and counted (for diagnostics)."""
        guarded = self._guard(callback, f'message on {topic}')
        name = topic if topic.startswith('/') else f'/{topic}'
        self.received.setdefault(name, 0)

        def counted(message):
            self.received[name] = self.received.get(name, 0) + 1
            return guarded(message)
        return super().create_subscription(msg_type, topic, counted, qos_profile, **kwargs)

    def create_service(self, srv_type, srv_name, callback, **kwargs):
        """Create a service whose callback is guarded (a failure answers the response)."""
        def failed(request, response):
            if hasattr(response, 'success'):
                response.success = False
            if hasattr(response, 'message'):
                response.message = 'internal error; see the node log'
            return response
        return super().create_service(
            srv_type, srv_name, self._guard(callback, f'service {srv_name}', failed), **kwargs)

    def create_timer(self, timer_period_sec, callback, **kwargs):
        """Create a timer whose callback is guarded."""
        name = getattr(callback, '__name__', 'timer')
        return super().create_timer(timer_period_sec, self._guard(callback, f'timer {name}'),
                                    **kwargs)


_signalled = []  # set once Ctrl-C or SIGTERM arrived
_starting = []  # set while rclpy, the node and its executor are being built
_stopping = []  # when the KeyboardInterrupt that ends the spin was raised (monotonic s)
# Set while the executor is spun in steps that look at _signalled between them: a
# KeyboardInterrupt raised by the handler wherever the main thread happens to be could land
# in rclpy's own constructors (a Task left half-built, whose __del__ then prints a
# traceback), and the EventsExecutor logs one raised in a callback and spins on.
_spun_in_steps = []
RESTOP_AFTER = 2.0  # s: still spinning this long after the stop was raised, raise it again


def _interrupt(signum, frame):
    _signalled.append(signum)
    # A stop that lands inside a constructor would leave a half-built object whose
    # destructor complains ('Exception ignored in ... Executor.__del__'): during start-up
    # the first one waits for the node to be whole (a second one stops at once).
    if _spun_in_steps:
        # Spun in steps (_spin): the loop sees the signal within WAKE_PERIOD; a raise here
        # could land inside rclpy's own objects (a half-built Task, found by a test).
        if not _stopping:
            _stopping.append(time.monotonic())
        return
    if _starting and len(_signalled) == 1:
        return
    _stop_once()


def _stop_once():
    """Raise the one KeyboardInterrupt that ends the spin; later signals are only counted."""
    # A second Ctrl-C that lands while the first is still unwinding (a busy machine, a
    # MultiThreadedExecutor) must not raise again outside run()'s guard: the node is already
    # on its way out, and it halts the arm first.
    if _stopping:
        return
    _stopping.append(time.monotonic())
    raise KeyboardInterrupt


# Set by a bringup (dressing_episode, the tests) that starts the node: the node stops when
# that process is gone (killed outright, it could not stop its nodes), so none is left
# behind holding a DDS domain, a port or the arm.
EXIT_WITH_PARENT = 'BAXTER_DRESSING_EXIT_WITH_PARENT'
_parent = []  # the pid of the process to exit with, when asked


def _wake():
    """Stop when the starting process is gone, or again when a stop asked for was lost."""
    if _parent and os.getppid() != _parent[0] and not _signalled:
        os.kill(os.getpid(), signal.SIGTERM)  # the clean stop of a SIGTERM
    elif _signalled and not _starting and (
            not _stopping or time.monotonic() - _stopping[0] > RESTOP_AFTER):
        # Still spinning well after a stop was asked for (the interrupt was swallowed where
        # it landed): ask again, through the main thread's handler, whatever thread runs this.
        _stopping.clear()
        os.kill(os.getpid(), signal.SIGTERM)


def run(node_class, args=None, executor_class=None):
    """
    Spin ``node_class()`` until Ctrl-C or SIGTERM, as ros2/examples' minimal_publisher does.

    ``executor_class`` spins the node instead of the one BAXTER_DRESSING_EXECUTOR names
    (SingleThreadedExecutor for a node the EventsExecutor cannot spin). Files the node
    writes (its ROS log too) are private to the user: the umask is set before rclpy starts
    logging. rclpy's own signal handlers are left out
    so that a Ctrl-C or SIGTERM reaches the node while its context still works: its
    ``on_shutdown`` can then still halt the arm or publish a last report, and the process
    exits 0 without a traceback, also on a second Ctrl-C.
    """
    os.umask(PRIVATE_UMASK)
    if os.environ.get(EXIT_WITH_PARENT) == '1':
        _parent.append(os.getppid())
    exit_code = 0
    node = None
    try:
        _starting.append(True)
        signal.signal(signal.SIGTERM, _interrupt)
        signal.signal(signal.SIGINT, _interrupt)
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = node_class()
        executor = (executor_class or default_executor_class())()
        executor.add_node(node)
        _starting.clear()
        if _signalled:
            _stop_once()  # a stop asked for while the node was being built
        # Every GuardedNode has a wall-clock timer, so the wait returns often enough for a
        # Ctrl-C or SIGTERM to be seen within WAKE_PERIOD.
        profile_dir = os.environ.get(PROFILE_DIR)
        if profile_dir:
            _spin_profiled(executor, node, profile_dir)
        else:
            _spin(executor)
    except StartupError as error:
        rclpy.logging.get_logger(getattr(node_class, 'NODE_NAME', 'baxter_dressing')).fatal(
            str(error))
        exit_code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: B902
        # A signal that lands inside rclpy's C++ code (taking a message) can surface as a
        # RuntimeError of the binding instead of a KeyboardInterrupt: it is the same stop.
        if not _signalled:
            raise
    finally:
        _shut_down(node)
    if exit_code:
        sys.exit(exit_code)


# Which executor spins a node that does not ask for its own: 'events' (rclpy's experimental
# EventsExecutor, C++, far less overhead a callback; the default) or 'single'
# (SingleThreadedExecutor, rclpy's standard one).
EXECUTOR = 'BAXTER_DRESSING_EXECUTOR'
DEFAULT_EXECUTOR = 'events'


def default_executor_class():
    """Return the executor class the environment's BAXTER_DRESSING_EXECUTOR names."""
    name = os.environ.get(EXECUTOR, '') or DEFAULT_EXECUTOR
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor
    if name != 'single':
        raise StartupError(f'{EXECUTOR} must be events or single, got {name!r}')
    return SingleThreadedExecutor


# Set to a folder: every node spins under cProfile and writes <node>.prof into it when it
# stops (where an episode's CPU time goes: python -m pstats, or snakeviz).
PROFILE_DIR = 'BAXTER_DRESSING_PROFILE_DIR'


def _spin(executor):
    """Spin in steps of WAKE_PERIOD until a signal, then raise KeyboardInterrupt here."""
    _spun_in_steps.append(True)
    try:
        while not _signalled and rclpy.ok():
            executor.spin_once(timeout_sec=WAKE_PERIOD)
    finally:
        _spun_in_steps.clear()
    if _signalled:
        raise KeyboardInterrupt


def _spin_profiled(executor, node, folder):
    import cProfile
    profile = cProfile.Profile()
    profile.enable()
    try:
        _spin(executor)
    finally:
        profile.disable()
        os.makedirs(folder, exist_ok=True)
        profile.dump_stats(os.path.join(folder, f'{node.get_name()}.prof'))


def _shut_down(node):
    """Let the node halt what it drives, destroy it, shut rclpy down; never a traceback."""
    # A second Ctrl-C (or a SIGTERM after it) must not cut the shutdown short: the node is
    # already on its way out, and it halts the arm first.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    steps = (lambda: node is not None and node.on_shutdown(),
             lambda: node is not None and node.destroy_node(), rclpy.try_shutdown)
    for step in steps:
        try:
            step()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception as error:  # noqa: B902 (shutting down: report and go on)
            print(f'shutdown: {type(error).__name__}: {error}', file=sys.stderr)
