"""Batch renormalisation (Ioffe 2017, arXiv 1702.03275), the normalisation of CrossQ's nets.

Per feature, on a training batch x (B rows) with batch mean mu_B and biased variance var_B,
sigma_B = sqrt(var_B + eps), and running statistics (mu, var), sigma = sqrt(var + eps):

    during warm-up (the first ``warmup_steps`` training passes): plain batch norm
        x_hat = (x - mu_B) / sigma_B
    after it:
        r     = clip(sigma_B / sigma, 1/r_max, r_max)          (no gradient)
        d     = clip((mu_B - mu) / sigma, -d_max, d_max)        (no gradient)
        x_hat = (x - mu_B) / sigma_B * r + d
    then, in both:
        y     = weight * x_hat + bias
        mu   <- mu  + momentum (mu_B - mu)
        var  <- var + momentum (var_B B / (B - 1) - var)
        steps <- steps + 1

In eval mode (the env runners' forward passes, checkpoint tests, the learner's target and
actor-loss passes where CrossQ asks for them) it normalises with the running statistics only,
y = weight (x - mu) / sigma + bias, and changes nothing. r and d make the training output
the eval output whenever the batch statistics lie within the clip of the running ones, which
is what lets CrossQ bootstrap from the critic it trains (Bhatt et al. 2024, section 4).

Choices: the normalisation takes the biased batch variance, the running variance the
unbiased one (torch's BatchNorm's convention, and sb3-contrib's running update; sbx's takes
the biased one: they differ by B / (B - 1), 0.2 % at CrossQ's 512 rows), so that warm-up is
exactly torch's fused batch-norm kernel, forward and backward (docs/crossq.md has what it
saves). Warm-up ends when ``steps`` reaches ``warmup_steps`` (sbx's); r_max 3 and d_max 5 are
fixed (the paper relaxes them over 40k steps after a 5k-step warm-up; the CrossQ code keeps
them fixed). ``momentum`` is the weight of a new batch (torch's convention; sbx's decay 0.99
is momentum 0.01).
"""
from __future__ import annotations

from ray.rllib.utils.framework import try_import_torch

torch, nn = try_import_torch()

#: Largest scale correction r (and 1/r the smallest), Ioffe 2017 and CrossQ's code.
R_MAX = 3.0
#: Largest shift correction |d|, in running standard deviations.
D_MAX = 5.0


class BatchRenorm1d(nn.Module):
    """Batch renormalisation over the batch dimension of (B, num_features) inputs.

    Args:
        num_features: Width of the input.
        momentum: Weight of each training batch in the running statistics.
        eps: Added to every variance before its square root.
        warmup_steps: Training passes normalised with the batch statistics alone (plain
            batch norm) before r and d are applied.
        r_max, d_max: The clip of r (to [1/r_max, r_max]) and of d (to [-d_max, d_max]).
    """

    def __init__(self, num_features: int, *, momentum: float, eps: float, warmup_steps: int,
                 r_max: float = R_MAX, d_max: float = D_MAX):
        super().__init__()
        if not 0.0 < momentum <= 1.0:
            raise ValueError(f"batch renorm momentum must be in (0, 1], got {momentum}")
        if not eps > 0.0:
            raise ValueError(f"batch renorm eps must be > 0, got {eps}")
        self.num_features = int(num_features)
        self.momentum = float(momentum)
        self.eps = float(eps)
        self.warmup_steps = int(warmup_steps)
        self.r_max = float(r_max)
        self.d_max = float(d_max)
        self.weight = nn.Parameter(torch.ones(self.num_features))
        self.bias = nn.Parameter(torch.zeros(self.num_features))
        # Buffers: in the state dict, so they reach the env runners and the checkpoints.
        self.register_buffer("running_mean", torch.zeros(self.num_features))
        self.register_buffer("running_var", torch.ones(self.num_features))
        self.register_buffer("steps", torch.zeros((), dtype=torch.long))

    @property
    def warmed_up(self) -> bool:
        """Whether a training pass now applies r and d (warm-up over)."""
        return int(self.steps) >= self.warmup_steps

    def forward(self, x):
        if not self.training or not self.warmed_up:
            # Eval, and plain batch norm during warm-up: torch's fused kernel (in training
            # mode it updates the running statistics too).
            if self.training:
                self.steps += 1
            return nn.functional.batch_norm(x, self.running_mean, self.running_var, self.weight,
                                            self.bias, training=self.training,
                                            momentum=self.momentum, eps=self.eps)
        var_b, mean_b = torch.var_mean(x, dim=0, correction=0)
        inv_std_b = torch.rsqrt(var_b + self.eps)
        # y = x * scale + shift with scale = weight r / sigma_B, shift = bias + weight
        # (d - mu_B r / sigma_B): one pass over the batch; gradients flow through mu_B and
        # sigma_B as in batch norm, not through r and d.
        with torch.no_grad():
            inv_std = torch.rsqrt(self.running_var + self.eps)
            r = ((var_b + self.eps).sqrt() * inv_std).clamp(1.0 / self.r_max, self.r_max)
            d = ((mean_b - self.running_mean) * inv_std).clamp(-self.d_max, self.d_max)
        scale = self.weight * inv_std_b * r
        shift = self.bias + self.weight * d - mean_b * scale
        with torch.no_grad():
            rows = x.shape[0]
            self.running_mean.lerp_(mean_b.detach(), self.momentum)
            self.running_var.lerp_(var_b.detach() * (rows / max(rows - 1, 1)), self.momentum)
            self.steps += 1
        return torch.addcmul(shift, x, scale)

    def extra_repr(self) -> str:
        return (f"{self.num_features}, momentum={self.momentum}, eps={self.eps}, "
                f"warmup_steps={self.warmup_steps}, r_max={self.r_max}, d_max={self.d_max}")
