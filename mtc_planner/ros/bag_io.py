# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The rclpy side of recording and replay: QoS profiles as rosbag2 stores them, message classes.

rosbag2 stores the QoS each publisher offered (``offered_qos_profiles``) and chooses QoS from
them as this module does:

- recording (``request_qos``): reliable only if every publisher is reliable, transient-local
  only if every publisher is, so the subscription matches all publishers
  (``Rosbag2QoS::adapt_request_to_offers``);
- replay (``offer_qos``): the recorded profile when all publishers offered effectively the same
  one, else the default reliable/volatile profile (``Rosbag2QoS::adapt_offer_to_recorded_offers``).
"""

import importlib

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from mtc_planner.bag.schema import normalize_type_name

__all__ = ['message_class', 'offer_qos', 'profile_from_qos', 'qos_from_profile', 'request_qos']

_NS_PER_S = 1_000_000_000
_POLICIES = {
    'history': HistoryPolicy,
    'reliability': ReliabilityPolicy,
    'durability': DurabilityPolicy,
    'liveliness': LivelinessPolicy,
}
_DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')
# Policies that decide whether a publisher and a subscription match (history and lifespan
# do not), compared to tell whether recorded publishers offered the same QoS.
_COMPATIBILITY_KEYS = ('reliability', 'durability', 'deadline', 'liveliness',
                       'liveliness_lease_duration')


def _duration_dict(duration):
    nanoseconds = int(duration.nanoseconds)
    return {'sec': nanoseconds // _NS_PER_S, 'nsec': nanoseconds % _NS_PER_S}


def profile_from_qos(qos):
    """
    Convert an rclpy QoS profile to the dict rosbag2 stores (``offered_qos_profiles`` entry).

    Parameters
    ----------
    qos : rclpy.qos.QoSProfile
        E.g. ``TopicEndpointInfo.qos_profile`` of a discovered publisher.

    Returns
    -------
    dict
        Keys as :func:`mtc_planner.bag.writer.qos_profiles_yaml` takes them; policies as
        rmw's lower-case names, durations as ``{'sec', 'nsec'}``.

    """
    return {
        'history': qos.history.name.lower(),
        'depth': int(qos.depth),
        'reliability': qos.reliability.name.lower(),
        'durability': qos.durability.name.lower(),
        'deadline': _duration_dict(qos.deadline),
        'lifespan': _duration_dict(qos.lifespan),
        'liveliness': qos.liveliness.name.lower(),
        'liveliness_lease_duration': _duration_dict(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def _policy(key, profile):
    value = str(profile.get(key, 'system_default'))
    try:
        return _POLICIES[key][value.upper()]
    except KeyError:
        raise ValueError(f'{key} must be one of '
                         f'{[p.name.lower() for p in _POLICIES[key]]}, got {value!r}') from None


def qos_from_profile(profile, depth=10):
    """
    Convert a stored profile dict back to an rclpy QoS profile.

    Parameters
    ----------
    profile : dict
        As :func:`profile_from_qos` returns it, or as read from a bag.
    depth : int, optional
        History depth used when the profile's history is not ``keep_last`` with a positive
        depth (discovery reports history ``unknown``, depth 0).

    Returns
    -------
    rclpy.qos.QoSProfile

    Raises
    ------
    ValueError
        If a policy name is unknown.

    """
    history = _policy('history', profile)
    stored_depth = int(profile.get('depth', 0))
    if history is HistoryPolicy.KEEP_ALL:
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL)
    else:
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST,
                         depth=stored_depth if history is HistoryPolicy.KEEP_LAST
                         and stored_depth > 0 else depth)
    qos.reliability = _policy('reliability', profile)
    qos.durability = _policy('durability', profile)
    qos.liveliness = _policy('liveliness', profile)
    for key in _DURATIONS:
        value = profile.get(key)
        if value is not None:
            setattr(qos, key, Duration(seconds=int(value['sec']),
                                       nanoseconds=int(value['nsec'])))
    qos.avoid_ros_namespace_conventions = bool(
        profile.get('avoid_ros_namespace_conventions', False))
    return qos


def request_qos(profiles, depth):
    """
    Return the subscription QoS that matches every one of the offered profiles.

    Parameters
    ----------
    profiles : sequence of dict
        Offered profiles of the topic's publishers (:func:`profile_from_qos`).
    depth : int
        Keep-last depth of the subscription.

    Returns
    -------
    rclpy.qos.QoSProfile
        Reliable if all publishers are reliable, else best effort; transient local if all
        are, else volatile.

    """
    reliable = bool(profiles) and all(p['reliability'] == 'reliable' for p in profiles)
    latched = bool(profiles) and all(p['durability'] == 'transient_local' for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def offer_qos(profiles, depth):
    """
    Return the publisher QoS with which to replay a topic recorded with `profiles`.

    Parameters
    ----------
    profiles : sequence of dict
        The recorded ``offered_qos_profiles`` of the topic.
    depth : int
        Keep-last depth of the replay publisher.

    Returns
    -------
    rclpy.qos.QoSProfile
        The recorded profile (keep-last `depth`) when all publishers offered the same
        compatibility policies, else reliable, volatile, keep-last `depth`.

    """
    profiles = list(profiles)
    if profiles and all(all(p.get(key) == profiles[0].get(key) for key in _COMPATIBILITY_KEYS)
                        for p in profiles):
        return qos_from_profile(dict(profiles[0], history='keep_last', depth=depth))
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def message_class(type_name):
    """
    Import the Python class of an interface type.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``; the derived types of services (``pkg/srv/S_Request``,
        ``S_Response``, ``S_Event``) and actions (``pkg/action/A_Goal``,
        ``A_FeedbackMessage``, ``A_SendGoal_Request``...) too.

    Returns
    -------
    type
        The message class.

    Raises
    ------
    LookupError
        If the type is not installed for Python.
    ValueError
        If `type_name` is not a valid type name.

    """
    package, namespace, name = normalize_type_name(type_name).split('/')
    try:
        module = importlib.import_module(f'{package}.{namespace}')
        if hasattr(module, name):
            return getattr(module, name)
        base, *parts = name.split('_')
        interface = getattr(module, base)
        if hasattr(interface, parts[0]):
            return getattr(interface, parts[0])
        if parts == ['FeedbackMessage']:
            return interface.Impl.FeedbackMessage
        service = getattr(interface.Impl, parts[0] + 'Service')
        return getattr(service, parts[1])
    except (ImportError, AttributeError, IndexError) as error:
        raise LookupError(f'message type {type_name} is not installed for Python: '
                          f'{error}') from None
