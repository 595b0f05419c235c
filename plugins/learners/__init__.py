"""Policy-learner plugins (``sb3-ppo`` and ``sb3-sac`` import stable-baselines3 only when used;
``td3-bc`` and ``filtered-bc`` are model-free, trained on the learned model's data)."""

from pbrl_bench import hookimpl


@hookimpl
def pbrl_bench_learners():
    return {
        "tabular-dp": "pbrl_bench_plugins.learners.tabular_dp:TabularDP",
        "factored-dp": "pbrl_bench_plugins.learners.factored_dp:FactoredDP",
        "sb3-ppo": "pbrl_bench_plugins.learners.sb3_ppo:SB3PPO",
        "sb3-sac": "pbrl_bench_plugins.learners.sb3_sac:SB3SAC",
        "td3-bc": "pbrl_bench_plugins.learners.td3_bc:TD3BC",
        "filtered-bc": "pbrl_bench_plugins.learners.filtered_bc:FilteredBC",
    }
