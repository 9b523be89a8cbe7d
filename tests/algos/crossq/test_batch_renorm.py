"""Batch renormalisation (algos.crossq.batch_renorm) on a small fixed input, by hand:
x has two features, [0, 2, 4, 6] (mean 3, biased variance 5, unbiased 20/3) and [2, 2, 6, 6]
(mean 4, variance 4, unbiased 16/3); eps is 1e-12 (torch's kernel wants it > 0), below float32's resolution of these variances,
so every number below is exact arithmetic.
The normalisation takes the biased variance, the running statistics the unbiased one."""
import math

import numpy as np
import pytest
import torch

from algos.crossq.batch_renorm import D_MAX, R_MAX, BatchRenorm1d

X = torch.tensor([[0.0, 2.0], [2.0, 2.0], [4.0, 6.0], [6.0, 6.0]])
S5 = math.sqrt(5.0)
#: The running variances after one pass from 1: 1 + 0.1 (unbiased variance - 1).
V0, V1 = 1 + 0.1 * (20 / 3 - 1), 1 + 0.1 * (16 / 3 - 1)


def _layer(warmup_steps=1, momentum=0.1):
    return BatchRenorm1d(2, momentum=momentum, eps=1e-12, warmup_steps=warmup_steps)


def _close(got, want):
    np.testing.assert_allclose(got.detach().numpy(), np.asarray(want, dtype=np.float64),
                               rtol=1e-6, atol=1e-6)


def test_warm_up_is_batch_norm_and_updates_the_running_statistics():
    brn = _layer(warmup_steps=2)
    y = brn(X)
    _close(y[:, 0], [-3 / S5, -1 / S5, 1 / S5, 3 / S5])
    _close(y[:, 1], [-1, -1, 1, 1])
    # running <- running + 0.1 (batch - running), from mean 0 and variance 1
    _close(brn.running_mean, [0.3, 0.4])
    _close(brn.running_var, [V0, V1])
    assert int(brn.steps) == 1 and not brn.warmed_up
    brn(X)  # the second warm-up pass: still plain batch norm
    _close(brn.running_mean, [0.3 + 0.1 * (3 - 0.3), 0.4 + 0.1 * (4 - 0.4)])
    assert int(brn.steps) == 2 and brn.warmed_up


def test_after_warm_up_r_and_d_correct_towards_the_running_statistics():
    brn = _layer(warmup_steps=1)
    brn(X)  # warm-up pass: running mean (0.3, 0.4), variance (V0, V1) = (1.57, 1.43)
    y = brn(X)
    r = [S5 / math.sqrt(V0), 2 / math.sqrt(V1)]    # 1.79 and 1.67: inside [1/3, 3]
    d = [2.7 / math.sqrt(V0), 3.6 / math.sqrt(V1)]  # 2.16 and 3.01: inside [-5, 5]
    _close(y[:, 0], [(v - 3) / S5 * r[0] + d[0] for v in (0, 2, 4, 6)])
    _close(y[:, 1], [(v - 4) / 2 * r[1] + d[1] for v in (2, 2, 6, 6)])
    # The renorm pass updates the statistics as a warm-up pass does.
    _close(brn.running_mean, [0.3 + 0.1 * (3 - 0.3), 0.4 + 0.1 * (4 - 0.4)])
    _close(brn.running_var, [V0 + 0.1 * (20 / 3 - V0), V1 + 0.1 * (16 / 3 - V1)])


def test_r_and_d_are_clipped():
    brn = _layer(warmup_steps=0)
    with torch.no_grad():
        # feature 0: r = sqrt(5) / 0.5 = 4.47 -> 3, d = 3 / 0.5 = 6 -> 5;
        # feature 1: r = 2 / 10 = 0.2 -> 1/3, d = (4 - 64) / 10 = -6 -> -5.
        brn.running_mean.copy_(torch.tensor([0.0, 64.0]))
        brn.running_var.copy_(torch.tensor([0.25, 100.0]))
    y = brn(X)
    assert (R_MAX, D_MAX) == (3.0, 5.0)
    _close(y[:, 0], [(v - 3) / S5 * 3 + 5 for v in (0, 2, 4, 6)])
    _close(y[:, 1], [(v - 4) / 2 / 3 - 5 for v in (2, 2, 6, 6)])


def test_eval_mode_uses_the_running_statistics_and_changes_nothing():
    brn = _layer()
    brn(X)
    with torch.no_grad():
        brn.weight.copy_(torch.tensor([2.0, 1.0]))
        brn.bias.copy_(torch.tensor([0.0, -1.0]))
    state = {k: v.clone() for k, v in brn.state_dict().items()}
    brn.eval()
    y = brn(X[:1])  # one row: no batch statistics needed (the env runners' forward pass)
    _close(y[0], [2 * (0 - 0.3) / math.sqrt(V0), (2 - 0.4) / math.sqrt(V1) - 1])
    for k, v in brn.state_dict().items():
        assert torch.equal(v, state[k]), k


def test_training_output_equals_eval_output_when_the_statistics_agree():
    brn = BatchRenorm1d(2, momentum=0.1, eps=1e-3, warmup_steps=0)
    with torch.no_grad():
        brn.running_mean.copy_(X.mean(0))
        brn.running_var.copy_(X.var(0, correction=0))  # the batch's own: r = 1, d = 0
    brn.eval()
    want = brn(X)
    brn.train()
    _close(brn(X), want.detach().numpy())  # r = 1, d = 0


def test_r_and_d_carry_no_gradient():
    # With r and d held fixed, each output column is a normalised batch plus constants, and
    # sum(y) does not depend on x; differentiating d would give d sum(y)/dx = 1/sigma.
    brn = _layer(warmup_steps=1)
    brn(X)
    x = X.clone().requires_grad_(True)
    brn(x).sum().backward()
    _close(x.grad, np.zeros((4, 2)))
    # Any other loss: the gradient of batch norm times the constants r (and d, which drops out).
    brn = _layer(warmup_steps=1)
    brn(X)
    c = torch.tensor([[1.0, -2.0], [0.5, 3.0], [2.0, 1.0], [-1.0, 0.0]])
    x = X.clone().requires_grad_(True)
    (brn(x) * c).sum().backward()
    r = torch.tensor([S5 / math.sqrt(V0), 2 / math.sqrt(V1)])
    x_ref = X.clone().requires_grad_(True)
    mean, var = x_ref.mean(0), x_ref.var(0, correction=0)
    (((x_ref - mean) / var.sqrt() * r) * c).sum().backward()
    _close(x.grad, x_ref.grad.numpy())
    assert brn.weight.grad is not None


def test_state_dict_holds_the_statistics_and_the_step_count():
    brn = _layer()
    brn(X)
    state = brn.state_dict()
    assert set(state) == {"weight", "bias", "running_mean", "running_var", "steps"}
    fresh = _layer()
    fresh.load_state_dict(state)
    assert int(fresh.steps) == 1 and fresh.warmed_up
    with pytest.raises(ValueError, match="momentum"):
        BatchRenorm1d(2, momentum=0.0, eps=1e-3, warmup_steps=1)
    with pytest.raises(ValueError, match="eps"):
        BatchRenorm1d(2, momentum=0.1, eps=0.0, warmup_steps=1)
