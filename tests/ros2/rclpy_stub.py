#!/usr/bin/env python3
"""A stand-in for a ROS 2 install, for testing exported nodes where no ROS is installed:
`python3 rclpy_stub.py SCRIPT.py [ARGS...]` registers small `rclpy`, `action_msgs`,
`builtin_interfaces`, `control_msgs`, `franka_msgs`, `sensor_msgs` and `trajectory_msgs`
modules, then runs SCRIPT as __main__ on a virtual clock (10 ms per spin).

The simulated robot: action servers become ready at STUB_READY_AFTER seconds (default
1.5); a trajectory goal succeeds once its last point's time has passed and leaves the arm
there; gripper goals succeed after 50 ms; /joint_states is delivered every 10 ms from the
arm's pose (STUB_Q0 at the start). Every call the script makes (clients, goals with their
full content, publishers, subscriptions, cancels, log lines) is written as JSON to STUB_LOG
when the script ends."""

import atexit
import json
import os
import runpy
import sys
import types

READY_AFTER = float(os.environ.get('STUB_READY_AFTER', '1.5'))
Q0 = [float(v) for v in os.environ.get('STUB_Q0', '0.3 -0.5 0.2 -2.0 0.1 1.2 0.5').split()]
MAX_TIME = 600.0
LOG = {'events': [], 'publishers': [], 'subscriptions': [], 'logs': []}
STATE = {'t': 0.0, 'ok': False, 'q': list(Q0), 'pending': [], 'tasks': [], 'nodes': []}


def event(kind, **fields):
    LOG['events'].append({'t': round(STATE['t'], 6), 'kind': kind, **fields})


def to_data(obj):
    if isinstance(obj, Msg):
        return {k: to_data(getattr(obj, k)) for k in obj._fields}
    if isinstance(obj, (list, tuple)):
        return [to_data(v) for v in obj]
    return obj


class Msg:
    _fields = {}

    def __init__(self, **kw):
        for k, factory in self._fields.items():
            setattr(self, k, factory())
        for k, v in kw.items():
            if k not in self._fields:
                raise AttributeError(f'{type(self).__name__} has no field {k}')
            setattr(self, k, v)

    def __setattr__(self, k, v):
        if k not in self._fields:
            raise AttributeError(f'{type(self).__name__} has no field {k}')
        object.__setattr__(self, k, v)


def msg(type_name, **fields):
    return type(type_name, (Msg,), {'_fields': fields})


def module(name, **attrs):
    m = types.ModuleType(name)
    m.__dict__.update(attrs)
    sys.modules[name] = m
    return m


Time = msg('Time', sec=int, nanosec=int)
Duration = msg('Duration', sec=int, nanosec=int)
Header = msg('Header', stamp=Time, frame_id=str)
JointState = msg('JointState', header=Header, name=list, position=list, velocity=list,
                 effort=list)
JointTrajectoryPoint = msg('JointTrajectoryPoint', positions=list, velocities=list,
                           accelerations=list, effort=list, time_from_start=Duration)
JointTrajectory = msg('JointTrajectory', header=Header, joint_names=list, points=list)


def action(name, goal, result, feedback):
    return type(name, (), {'Goal': msg(f'{name}.Goal', **goal),
                           'Result': msg(f'{name}.Result', **result),
                           'Feedback': msg(f'{name}.Feedback', **feedback)})


FollowJointTrajectory = action(
    'FollowJointTrajectory',
    dict(trajectory=JointTrajectory, path_tolerance=list, goal_tolerance=list,
         goal_time_tolerance=Duration),
    dict(error_code=int, error_string=str),
    dict(joint_names=list))
GripperCommandMsg = msg('GripperCommand', position=float, max_effort=float)
GripperCommand = action('GripperCommand', dict(command=GripperCommandMsg),
                        dict(position=float, effort=float, stalled=bool, reached_goal=bool),
                        dict(position=float))
GraspEpsilon = msg('GraspEpsilon', inner=float, outer=float)
Grasp = action('Grasp', dict(width=float, epsilon=GraspEpsilon, speed=float, force=float),
               dict(success=bool, error=str), dict(current_width=float))
Move = action('Move', dict(width=float, speed=float), dict(success=bool, error=str),
              dict(current_width=float))


class GoalStatus:
    STATUS_UNKNOWN = 0
    STATUS_ACCEPTED = 1
    STATUS_EXECUTING = 2
    STATUS_CANCELING = 3
    STATUS_SUCCEEDED = 4
    STATUS_CANCELED = 5
    STATUS_ABORTED = 6


class Future:
    def __init__(self):
        self._done, self._result, self._callbacks = False, None, []

    def result(self):
        return self._result

    def done(self):
        return self._done

    def add_done_callback(self, cb):
        if self._done:
            STATE['pending'].append(lambda: cb(self))
        else:
            self._callbacks.append(cb)

    def set_result(self, value):
        self._result, self._done = value, True
        for cb in self._callbacks:
            STATE['pending'].append(lambda cb=cb: cb(self))


class Response:
    def __init__(self, status, result):
        self.status, self.result = status, result


class GoalHandle:
    def __init__(self, client, goal):
        self.accepted = True
        self.client, self.goal = client, goal
        self.result_future = Future()

    def get_result_async(self):
        return self.result_future

    def cancel_goal_async(self):
        event('cancel', action=self.client.name)
        f = Future()
        f.set_result(None)
        return f


class ActionClient:
    def __init__(self, node, action_type, name, **_kw):
        self.type, self.name = action_type, name
        event('client', action=name, type=action_type.__name__)

    def server_is_ready(self):
        return STATE['t'] >= READY_AFTER

    def wait_for_server(self, timeout_sec=None):
        return self.server_is_ready()

    def send_goal_async(self, goal, feedback_callback=None):
        if not isinstance(goal, self.type.Goal):
            raise TypeError(f'{self.name}: goal of type {type(goal).__name__}')
        event('goal', action=self.name, type=self.type.__name__,
              server_ready=self.server_is_ready(), goal=to_data(goal))
        handle = GoalHandle(self, goal)
        accepted = Future()
        STATE['pending'].append(lambda: accepted.set_result(handle))
        if self.type is FollowJointTrajectory:
            pts = goal.trajectory.points
            last = pts[-1].time_from_start if pts else Duration()
            done_at = STATE['t'] + last.sec + last.nanosec * 1e-9
            final = list(pts[-1].positions) if pts else None
            result = self.type.Result(error_code=0)
        else:
            done_at, final = STATE['t'] + 0.05, None
            result = self.type.Result()
            if hasattr(result, 'success'):
                result.success = True
        STATE['tasks'].append((done_at, handle, final, result))
        return accepted


class Logger:
    def _log(self, level, text):
        LOG['logs'].append({'t': round(STATE['t'], 6), 'level': level, 'text': str(text)})
        print(f'[{level}] [{STATE["t"]:8.2f}] {text}', file=sys.stderr)

    def info(self, text):
        self._log('INFO', text)

    def warn(self, text):
        self._log('WARN', text)

    warning = warn

    def error(self, text):
        self._log('ERROR', text)


class Stamp:
    def __init__(self, ns):
        self.nanoseconds = ns

    def to_msg(self):
        return Time(sec=self.nanoseconds // 10**9, nanosec=self.nanoseconds % 10**9)


class Clock:
    def now(self):
        return Stamp(int(round(STATE['t'] * 1e9)))


class Parameter:
    def __init__(self, name, value):
        self.name, self.value = name, value


class Publisher:
    def __init__(self, topic):
        self.topic = topic

    def publish(self, m):
        event('publish', topic=self.topic)


class Node:
    def __init__(self, name, **_kw):
        self._name, self._timers, self._subs = name, [], []
        self._overrides = {}
        args = sys.argv[1:]
        for i, a in enumerate(args):
            if a == '-p' and i + 1 < len(args) and ':=' in args[i + 1]:
                k, v = args[i + 1].split(':=', 1)
                self._overrides[k] = v
        STATE['nodes'].append(self)

    def declare_parameter(self, name, default=None):
        value = self._overrides.get(name, default)
        if name in self._overrides and isinstance(default, float):
            value = float(value)
        return Parameter(name, value)

    def create_timer(self, period, cb):
        timer = {'period': period, 'next': STATE['t'] + period, 'cb': cb, 'on': True}
        self._timers.append(timer)
        return types.SimpleNamespace(cancel=lambda: timer.update(on=False))

    def create_subscription(self, msg_type, topic, cb, qos):
        LOG['subscriptions'].append(topic)
        self._subs.append((topic, cb))

    def create_publisher(self, msg_type, topic, qos):
        LOG['publishers'].append(topic)
        return Publisher(topic)

    def get_logger(self):
        return Logger()

    def get_clock(self):
        return Clock()

    def destroy_node(self):
        event('destroy_node')


def init(args=None):
    STATE['ok'] = True


def ok():
    return STATE['ok']


def shutdown():
    STATE['ok'] = False


def spin_once(node=None, timeout_sec=None):
    """One 10 ms slice: callbacks due, server results due, a joint state, timers."""
    pending, STATE['pending'] = STATE['pending'], []
    for cb in pending:
        cb()
    for task in [t for t in STATE['tasks'] if t[0] <= STATE['t']]:
        STATE['tasks'].remove(task)
        _, handle, final, result = task
        if final is not None:
            STATE['q'] = final
        handle.result_future.set_result(Response(GoalStatus.STATUS_SUCCEEDED, result))
    for n in STATE['nodes']:
        for topic, cb in n._subs:
            if topic == '/joint_states':
                names = [f'panda_joint{i + 1}' for i in range(len(STATE['q']))]
                cb(JointState(name=names, position=list(STATE['q'])))
        for timer in n._timers:
            if timer['on'] and timer['next'] <= STATE['t'] + 1e-9:
                timer['next'] += timer['period']
                timer['cb']()
    STATE['t'] += 0.01
    if STATE['t'] > MAX_TIME:
        raise SystemExit(f'stub: no end after {MAX_TIME} s of virtual time')


def spin(node=None):
    while STATE['ok']:
        spin_once(node)


def write_log():
    path = os.environ.get('STUB_LOG')
    if path:
        with open(path, 'w') as f:
            json.dump(LOG, f)


rclpy = module('rclpy', init=init, ok=ok, shutdown=shutdown, spin_once=spin_once, spin=spin)
rclpy.node = module('rclpy.node', Node=Node)
rclpy.action = module('rclpy.action', ActionClient=ActionClient)
module('action_msgs')
module('action_msgs.msg', GoalStatus=GoalStatus)
module('builtin_interfaces')
module('builtin_interfaces.msg', Time=Time, Duration=Duration)
module('sensor_msgs')
module('sensor_msgs.msg', JointState=JointState)
module('trajectory_msgs')
module('trajectory_msgs.msg', JointTrajectory=JointTrajectory,
       JointTrajectoryPoint=JointTrajectoryPoint)
module('control_msgs')
module('control_msgs.action', FollowJointTrajectory=FollowJointTrajectory,
       GripperCommand=GripperCommand)
module('control_msgs.msg', GripperCommand=GripperCommandMsg)
module('franka_msgs')
module('franka_msgs.action', Grasp=Grasp, Move=Move)
module('franka_msgs.msg', GraspEpsilon=GraspEpsilon)

if __name__ == '__main__':
    atexit.register(write_log)
    script = sys.argv[1]
    sys.argv = sys.argv[1:]
    runpy.run_path(script, run_name='__main__')
