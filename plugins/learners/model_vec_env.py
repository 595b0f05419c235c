"""The bookkeeping every stable-baselines3 ``VecEnv`` over a batched learned model shares."""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.vec_env import VecEnv


class ModelVecEnv(VecEnv):
    """A ``VecEnv`` whose ``num_envs`` episodes are rows of one batched learned model: attributes
    and methods are the env's own for every index, nothing is wrapped, closing does nothing."""

    def close(self) -> None:
        return None

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self, method_name)(*args, **kwargs)] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)
