"""What the contract checks of every plugin kind share: :class:`Check`, running and
parametrizing checks, and the ``constructor`` rule."""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pbrl_bench.api.environment import Environment


def fail(message: str) -> AssertionError:
    return AssertionError(message)


def require(condition: Any, message: str) -> None:
    if not condition:
        raise fail(message)


@dataclass(frozen=True)
class Check:
    """One rule of a plugin's contract: ``check()`` returns normally or raises ``AssertionError``.

    plugin: what is checked (for test ids); rule: the rule's short name.
    """

    plugin: str
    rule: str
    run: Callable[[], Any]

    def __call__(self) -> Any:
        return self.run()

    @property
    def id(self) -> str:
        return f"{self.plugin}::{self.rule}"


def run_all(checks: Iterable[Check]) -> dict[str, Any]:
    """Run every check in order; ``{rule: what it returned}``."""
    return {check.rule: check() for check in checks}


def parametrize_with_checks(checks: Iterable[Check]) -> Any:
    """``pytest.mark.parametrize("check", checks)`` with each check's ``id``: one test per rule."""
    import pytest

    checks = list(checks)
    return pytest.mark.parametrize("check", checks, ids=[check.id for check in checks])


def once(fn: Callable[[], Any]) -> Callable[[], Any]:
    """``fn`` run at most once (checks of one plugin share an expensive run)."""
    cache: list[Any] = []

    def run() -> Any:
        if not cache:
            cache.append(fn())
        return cache[0]

    return run


def plugin_name(factory: Any) -> str:
    """A factory's name in check ids and messages (its ``__qualname__``, a partial's function's)."""
    while isinstance(factory, functools.partial):
        factory = factory.func
    return getattr(factory, "__qualname__", None) or str(factory)


def chain() -> Environment:
    """The toy chain, imported on first use: a sealed worker imports :mod:`pbrl_bench.testing` for
    the toy learner, and the chain's module is an environment module it may not import."""
    from pbrl_bench.testing.chain.environment import ChainEnvironment

    return ChainEnvironment()


def concrete_variant(env: Environment) -> str:
    """The first dataset variant that is a name rather than a pattern such as ``size-*``."""
    for variant in env.dataset_variants:
        if "*" not in variant:
            return variant
    raise fail(f"environment {env.name!r}: every dataset variant is a pattern; name at least one concrete variant")


def constructor_rule(kind: str, factory: Callable[..., Any], params: Mapping[str, Any] | None = None) -> None:
    """``factory(**params)`` keeps each named parameter of its ``__init__`` as an attribute of the
    same name, holding the value passed where ``params`` gives one (scikit-learn's rule).

    The harness itself never reads these attributes back: it rebuilds a plugin from its factory
    and the trial's ``*_params`` (a sealed worker calls ``factory(**strategy_params)``), so the
    rule is what lets a plugin be described, compared and copied by its settings, and catches a
    parameter taken and silently dropped. ``*args`` and ``**kwargs`` are exempt; a
    ``functools.partial`` counts its keywords as values passed.
    """
    label = f"{kind} {plugin_name(factory)!r}"
    params = dict(params or {})
    built = factory(**params)
    while isinstance(factory, functools.partial):
        params = {**factory.keywords, **params}
        factory = factory.func
    init = getattr(type(built), "__init__", object.__init__)
    if init is object.__init__:
        return
    for name, parameter in inspect.signature(init).parameters.items():
        if name == "self" or parameter.kind in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD):
            continue
        require(hasattr(built, name), f"{label}: __init__ takes {name!r} but does not keep it as self.{name}")
        if name in params:
            stored, given = getattr(built, name), params[name]
            require(stored is given or _equal(stored, given),
                    f"{label}: __init__ was given {name}={given!r} but keeps self.{name}={stored!r}")


def _equal(a: Any, b: Any) -> bool:
    try:
        return bool(a == b)
    except Exception:  # arrays and other values without a truth value
        return False
