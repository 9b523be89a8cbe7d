"""gustrun.resources: a trial's request that does not fit the cluster fails naming the short resource."""

from __future__ import annotations

import pytest

from gustrun.resources import ClusterResourceError, TrialResources, alive_node_resources, check_trial_fits


def _ppo(**env_runners):
    from ray.rllib.algorithms.ppo import PPOConfig

    return PPOConfig().environment("Pendulum-v1").env_runners(**env_runners)


def test_bundles_follow_rllibs_request():
    config = _ppo(num_env_runners=4).learners(num_learners=2, num_gpus_per_learner=1)
    needs = TrialResources.from_algorithm_config(config)
    roles = [b.role for b in needs.bundles]
    assert roles == ["main process"] + ["env runner"] * 4 + ["learner"] * 2
    # RLlib's own request, summed, is what we check against.
    request = config.algo_class.default_resource_request(config)
    assert needs.totals() == {"CPU": sum(b.get("CPU", 0) for b in request.bundles), "GPU": 2.0}
    assert needs.totals()["CPU"] == 5.0  # main 1 + 4 runners; GPU learners take 0 CPU ("auto")


def test_short_cpus_named_with_breakdown():
    needs = TrialResources.from_algorithm_config(_ppo(num_env_runners=4))
    with pytest.raises(ClusterResourceError) as err:
        check_trial_fits(needs, {"CPU": 2.0, "memory": 1e9})
    msg = str(err.value)
    assert "trial needs 5 CPUs" in msg
    assert "4 env runners x 1 CPU" in msg and "main process 1 CPU" in msg
    assert "the cluster has 2 CPUs" in msg
    assert "num_env_runners" in msg  # says what to change
    assert "\n" not in msg


def test_short_gpus_named_and_cpu_not_blamed():
    config = _ppo(num_env_runners=1).learners(num_learners=1, num_gpus_per_learner=1)
    with pytest.raises(ClusterResourceError) as err:
        check_trial_fits(TrialResources.from_algorithm_config(config), {"CPU": 16.0})
    msg = str(err.value)
    assert "trial needs 1 GPU: learner 1 GPU; the cluster has 0 GPUs" in msg
    assert "CPU" not in msg.split("Fix:")[0]
    assert "num_gpus_per_learner" in msg


def test_local_learner_gpu_counts_in_the_main_process():
    config = _ppo(num_env_runners=0).learners(num_learners=0, num_gpus_per_learner=1)
    needs = TrialResources.from_algorithm_config(config)
    assert needs.bundles[0].role == "main process" and needs.bundles[0].resources.get("GPU") == 1.0
    with pytest.raises(ClusterResourceError, match="main process 1 GPU"):
        check_trial_fits(needs, {"CPU": 4.0})


def test_fitting_request_passes_and_exact_fit_is_enough():
    needs = TrialResources.from_algorithm_config(_ppo(num_env_runners=3, num_cpus_per_env_runner=0.5))
    assert needs.totals()["CPU"] == pytest.approx(2.5)
    check_trial_fits(needs, {"CPU": 2.5})
    with pytest.raises(ClusterResourceError, match=r"3 env runners x 0.5 CPU"):
        check_trial_fits(needs, {"CPU": 2.0})


def test_a_bundle_must_fit_on_one_node():
    needs = TrialResources.from_bundles([("main process", {"CPU": 1}), ("learner", {"CPU": 1, "GPU": 2})])
    nodes = [{"CPU": 4.0, "GPU": 1.0}, {"CPU": 4.0, "GPU": 1.0}]
    check_trial_fits(needs, {"CPU": 8.0, "GPU": 2.0})  # the totals fit ...
    with pytest.raises(ClusterResourceError, match="one learner needs 1 CPU, 2 GPUs on a single node"):
        check_trial_fits(needs, {"CPU": 8.0, "GPU": 2.0}, nodes=nodes)  # ... but no node holds it
    check_trial_fits(needs, {"CPU": 8.0, "GPU": 2.0}, nodes=[{"CPU": 4.0, "GPU": 2.0}, {"CPU": 4.0}])


def test_custom_resources_are_checked_too():
    needs = TrialResources.from_bundles([("env runner", {"CPU": 1, "accelerator_type:A10G": 0.5})])
    with pytest.raises(ClusterResourceError, match="accelerator_type:A10G"):
        check_trial_fits(needs, {"CPU": 4.0})


def test_against_a_real_ray_cluster():
    """ray.cluster_resources() and ray.nodes() of a real (isolated, local) Ray feed the check."""
    import ray

    ray.init(address="local", num_cpus=2, num_gpus=0, include_dashboard=False, object_store_memory=80 * 1024**2)
    try:
        nodes = alive_node_resources()
        assert len(nodes) == 1 and nodes[0]["CPU"] == 2.0
        from gustrun.resources import cluster_capacity

        assert cluster_capacity() == (ray.cluster_resources(), nodes)  # no autoscaler here
        check_trial_fits(TrialResources.from_algorithm_config(_ppo(num_env_runners=1)), ray.cluster_resources(), nodes=nodes)
        with pytest.raises(ClusterResourceError, match="trial needs 5 CPUs.*the cluster has 2 CPUs"):
            check_trial_fits(TrialResources.from_algorithm_config(_ppo(num_env_runners=4)), ray.cluster_resources(), nodes=nodes)
    finally:
        ray.shutdown()


def _autoscaler_config(groups, max_resources=None):
    from ray.core.generated import autoscaler_pb2

    config = autoscaler_pb2.ClusterConfig()
    for name, resources, min_count, max_count in groups:
        g = config.node_group_configs.add()
        g.name, g.min_count, g.max_count = name, min_count, max_count
        for k, v in resources.items():
            g.resources[k] = v
    for k, v in (max_resources or {}).items():
        config.max_resources[k] = v
    return config


def test_autoscaling_capacity_counts_node_types_not_yet_started():
    from gustrun.resources import capacity_with_autoscaling

    # cluster/aws.yaml's shape: head 0 CPUs, one cpu_worker up (16), gpu_worker 0 of 2.
    now_totals, now_nodes = {"CPU": 16.0}, [{"CPU": 0.0}, {"CPU": 16.0}]
    config = _autoscaler_config([
        ("head", {"CPU": 0}, 1, 1), ("cpu_worker", {"CPU": 16}, 1, 8), ("gpu_worker", {"CPU": 4, "GPU": 1}, 0, 2),
    ])
    totals, nodes = capacity_with_autoscaling(now_totals, now_nodes, config)
    assert totals == {"CPU": 8 * 16 + 2 * 4.0, "GPU": 2.0}
    gpu_learner = TrialResources.from_bundles([("main process", {"CPU": 1}), ("learner", {"GPU": 1})])
    with pytest.raises(ClusterResourceError, match="GPU"):
        check_trial_fits(gpu_learner, now_totals, nodes=now_nodes)  # the nodes running now ...
    check_trial_fits(gpu_learner, totals, nodes=nodes)  # ... but the autoscaler can add one
    too_big = TrialResources.from_bundles([("learner", {"GPU": 2})])
    with pytest.raises(ClusterResourceError, match="on a single node"):
        check_trial_fits(too_big, totals, nodes=nodes)  # no node type has 2 GPUs


def test_autoscaling_capacity_respects_cluster_max_and_unbounded_groups():
    from gustrun.resources import capacity_with_autoscaling

    config = _autoscaler_config([("cpu", {"CPU": 4}, 0, -1)], max_resources={"CPU": 10})
    totals, _ = capacity_with_autoscaling({"CPU": 0.0}, [], config)
    assert totals["CPU"] == 10.0
    totals, _ = capacity_with_autoscaling({"CPU": 2.0}, [{"CPU": 2.0}], None)
    assert totals == {"CPU": 2.0}
