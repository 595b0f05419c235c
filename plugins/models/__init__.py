"""Model-family plugins: the learned transition models strategies simulate in and learners plan in.

``counts``, ``linear`` and ``mlp`` fit :class:`~pbrl_bench_plugins.models.tabular_model.EnsembleMeanModel`
(Discrete observations); ``factored`` fits a
:class:`~pbrl_bench_plugins.models.factored_model.FactoredEnsembleModel` (MultiDiscrete observations);
``gaussian`` fits a :class:`~pbrl_bench_plugins.models.gaussian_model.GaussianEnsembleModel`
(Box observations and actions).
"""

from pbrl_bench import hookimpl


@hookimpl
def pbrl_bench_models():
    return {
        "counts": "pbrl_bench_plugins.models.families:Counts",
        "linear": "pbrl_bench_plugins.models.families:Linear",
        "mlp": "pbrl_bench_plugins.models.families:MLP",
        "factored": "pbrl_bench_plugins.models.families:Factored",
        "gaussian": "pbrl_bench_plugins.models.families:Gaussian",
    }
