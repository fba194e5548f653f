# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Declared, bounded, validated ROS parameters for the nodes of this package.

A node lists its parameters as :class:`ParamSpec` rows (name, default, unit, range, read-only)
and a ``build(values)`` function that turns a {name: value} dict into the node's config
dataclass, raising ValueError naming the parameter. :func:`declare` declares every row with a
``ParameterDescriptor`` (description with the unit, ``FloatingPointRange`` /
``IntegerRange``); :func:`install_validation` rejects, in ``add_on_set_parameters_callback``,
any change for which ``build`` fails on the merged old and new values (so a combination, such
as an inertia below M S^2, is checked too), and rebuilds the config after an accepted change.
"""

from array import array
from dataclasses import dataclass
import math
from typing import Any, Callable, Optional, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)

from mtc_planner.core.arm import ArmParams, joint_names, link_count

__all__ = ['ParamSpec', 'declare', 'values', 'install_validation', 'arm_specs',
           'arm_params_from', 'check_range']

_ARM_FIELDS = (('mass', 'kg', 'link masses M_i'),
               ('length', 'm', 'link lengths L_i'),
               ('com', 'm', 'joint to centre-of-mass distances S_i'),
               ('inertia', 'kg*m^2', 'link inertias I_i about the proximal joint'),
               ('viscosity', 'N*m*s/rad', 'joint viscosities b_i'))


@dataclass(frozen=True)
class ParamSpec:
    """
    One declared parameter.

    Parameters
    ----------
    name : str
        Parameter name (snake_case, dotted groups).
    default : bool, int, float, str or list
        Default value; its type is the parameter's type.
    description : str
        What it sets, with the unit.
    low, high : float, optional
        Inclusive bounds (of every element, for arrays).
    read_only : bool
        Whether it can only be set at start-up.
    choices : sequence of str, optional
        Allowed values of a string parameter.

    """

    name: str
    default: Any
    description: str
    low: Optional[float] = None
    high: Optional[float] = None
    read_only: bool = False
    choices: Optional[Sequence[str]] = None

    def descriptor(self):
        """Return the ParameterDescriptor of this parameter."""
        text = self.description
        if self.choices:
            text += f' (one of: {", ".join(self.choices)})'
        desc = ParameterDescriptor(name=self.name, description=text, read_only=self.read_only)
        scalar = not isinstance(self.default, (list, tuple))
        if scalar and self.low is not None and self.high is not None:
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                desc.integer_range = [IntegerRange(from_value=int(self.low),
                                                   to_value=int(self.high), step=1)]
            elif isinstance(self.default, float):
                desc.floating_point_range = [FloatingPointRange(
                    from_value=float(self.low), to_value=float(self.high), step=0.0)]
        return desc


def check_range(spec, value):
    """
    Check a value against its spec's bounds and choices.

    Raises
    ------
    ValueError
        Naming the parameter.

    """
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    if spec.choices is not None and value not in spec.choices:
        raise ValueError(f'{spec.name} must be one of {list(spec.choices)}, got {value!r}')
    for item in items:
        if isinstance(item, (bool, str)):
            continue
        if not math.isfinite(item):
            raise ValueError(f'{spec.name} must be finite, got {value!r}')
        if spec.low is not None and item < spec.low:
            raise ValueError(f'{spec.name} must be >= {spec.low}, got {value!r}')
        if spec.high is not None and item > spec.high:
            raise ValueError(f'{spec.name} must be <= {spec.high}, got {value!r}')


def declare(node, specs):
    """Declare every spec's parameter on `node` with its default and descriptor."""
    node.declare_parameters('', [(s.name, s.default, s.descriptor()) for s in specs])


def values(node, specs):
    """Return the current values of the specs' parameters as a {name: value} dict."""
    out = {}
    for spec in specs:
        value = node.get_parameter(spec.name).value
        out[spec.name] = list(value) if isinstance(value, (list, tuple, array)) else value
    return out


def install_validation(node, specs, build: Callable[[dict], Any], on_change: Callable):
    """
    Validate parameter changes with `build` and report accepted configs to `on_change`.

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose parameters are declared.
    specs : sequence of ParamSpec
        Its parameters.
    build : callable
        ``build(values) -> config``, raising ValueError naming the bad parameter.
    on_change : callable
        ``on_change(config)``, called after a change has been accepted and applied.

    """
    by_name = {s.name: s for s in specs}

    def validate(parameters):
        merged = values(node, specs)
        try:
            for param in parameters:
                spec = by_name.get(param.name)
                if spec is None:
                    continue
                value = param.value
                if isinstance(spec.default, float) and isinstance(value, int) \
                        and not isinstance(value, bool):
                    value = float(value)
                if isinstance(value, (list, tuple, array)):
                    value = list(value)
                check_range(spec, value)
                merged[param.name] = value
            build(merged)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def applied(parameters):
        if any(p.name in by_name for p in parameters):
            on_change(build(values(node, specs)))

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(applied)


def arm_specs(prefix='arm', what='arm'):
    """
    Return the ParamSpecs of an arm's link parameters (defaults: Table 1 of Uno 1989).

    The arrays may have any length n >= 2 (an n-link arm, joints shoulder, elbow, wrist, ...),
    all the same.
    """
    table = ArmParams.uno1989().to_dict()
    return [ParamSpec(f'{prefix}.{name}', [float(v) for v in table[name]],
                      f'{what}: {text}, {unit}, one per link from the shoulder out (n >= 2 '
                      'links, every arm array of the same length)', low=0.0, high=1e3)
            for name, unit, text in _ARM_FIELDS]


def arm_params_from(vals, prefix='arm'):
    """
    Return the ArmParams held by `vals` (a {name: value} dict of :func:`arm_specs` names).

    The arm has n links, n the length most of the arrays share
    (:func:`~mtc_planner.core.arm.link_count`; 2 when they do not say).

    Raises
    ------
    ValueError
        Naming the parameter: an array of another length than the others (or of fewer than
        2 entries), a non-positive length, or parameters that ArmParams rejects.

    """
    arrays = {name: [float(v) for v in vals[f'{prefix}.{name}']] for name, _, _ in _ARM_FIELDS}
    n = link_count(len(value) for value in arrays.values())
    for name, value in arrays.items():
        if len(value) != n:
            raise ValueError(f'{prefix}.{name} must have {n} entries '
                             f'({", ".join(joint_names(n))}, as the other {prefix}.* '
                             f'arrays), got {len(value)}')
    if min(arrays['length']) <= 0.0:
        raise ValueError(f'{prefix}.length must be positive, got {arrays["length"]}')
    try:
        return ArmParams(**arrays)
    except ValueError as error:
        raise ValueError(f'{prefix}.{error}') from None
