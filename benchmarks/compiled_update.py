"""Does ``torch.compile`` make a DDPG update cheaper on this CPU? (issue 12, not a test)

    .venv/bin/python benchmarks/compiled_update.py [--batches 64 256] [--blocks 6] \
        [--calls 50] [--what step|nets]

One process, one torch thread. The update is DDPG's (algos/ddpg/ddpg_learner.py, one critic,
an actor step every update): target action and TD target without gradients, the critic's
squared TD error with fused Adam, the policy gradient through the critic into the actor
only (``torch.autograd.grad``), fused Adam, Polyak update of both targets with
``torch._foreach_lerp_``; 44-dim observations, 10 actions, 400-300 nets, concat critic.

``--what step`` compiles the whole update function, ``--what nets`` only the four networks'
forward passes. Eager and compiled copies start from the same weights; after 5 updates the
largest parameter difference is printed (float rounding, not a different update). Then both
are timed in ``--blocks`` alternating blocks of ``--calls`` updates, and it prints
``ratio eager/compiled batch=B: R`` (above 1: compiling pays).
"""
from __future__ import annotations

import argparse
import time

import torch
import torch.nn as nn

OBS, ACT = 44, 10


def _mlp(n_in: int, n_out: int, tanh: bool = False) -> nn.Sequential:
    layers = [nn.Linear(n_in, 400), nn.ReLU(), nn.Linear(400, 300), nn.ReLU(), nn.Linear(300, n_out)]
    return nn.Sequential(*(layers + [nn.Tanh()] if tanh else layers))


class Nets(nn.Module):
    def __init__(self):
        super().__init__()
        self.actor, self.critic = _mlp(OBS, ACT, tanh=True), _mlp(OBS + ACT, 1)
        self.target_actor, self.target_critic = _mlp(OBS, ACT, tanh=True), _mlp(OBS + ACT, 1)
        self.target_actor.load_state_dict(self.actor.state_dict())
        self.target_critic.load_state_dict(self.critic.state_dict())


def make(seed: int = 0):
    torch.manual_seed(seed)
    nets = Nets()
    critic_opt = torch.optim.Adam(nets.critic.parameters(), 1e-3, fused=True)
    actor_opt = torch.optim.Adam(nets.actor.parameters(), 1e-3, fused=True)
    return nets, critic_opt, actor_opt


def update(nets, critic_opt, actor_opt, obs, act, rew, term, next_obs, gamma=0.99, tau=0.005):
    with torch.no_grad():
        q_next = nets.target_critic(torch.cat([next_obs, nets.target_actor(next_obs)], -1))
        y = rew + gamma * (1.0 - term) * q_next.squeeze(-1)
    q = nets.critic(torch.cat([obs, act], -1)).squeeze(-1)
    critic_loss = ((q - y) ** 2).mean()
    critic_opt.zero_grad(set_to_none=True)
    critic_loss.backward()
    critic_opt.step()
    actor_loss = -nets.critic(torch.cat([obs, nets.actor(obs)], -1)).mean()
    params = list(nets.actor.parameters())
    for p, g in zip(params, torch.autograd.grad(actor_loss, params)):
        p.grad = g
    actor_opt.step()
    with torch.no_grad():
        torch._foreach_lerp_(list(nets.target_actor.parameters()), list(nets.actor.parameters()), tau)
        torch._foreach_lerp_(list(nets.target_critic.parameters()), list(nets.critic.parameters()), tau)
    return critic_loss.detach(), actor_loss.detach()


def _compiled(what: str):
    """(update function, state) for the compiled variant."""
    state = make()
    if what == "step":
        return torch.compile(update), state
    nets = state[0]
    for name in ("actor", "critic", "target_actor", "target_critic"):
        setattr(nets, name, torch.compile(getattr(nets, name)))
    return update, state


def _batches(batch: int, n: int = 8):
    g = torch.Generator().manual_seed(1)
    return [(torch.randn(batch, OBS, generator=g), torch.rand(batch, ACT, generator=g) * 2 - 1,
             torch.randn(batch, generator=g), torch.zeros(batch), torch.randn(batch, OBS, generator=g))
            for _ in range(n)]


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--batches", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--blocks", type=int, default=6)
    ap.add_argument("--calls", type=int, default=50)
    ap.add_argument("--what", choices=["step", "nets"], default="step")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    print(f"torch {torch.__version__}, 1 thread, compile: {args.what}", flush=True)
    out = {}
    for batch in args.batches:
        data = _batches(batch)
        eager_state = make()
        fn, compiled_state = _compiled(args.what)
        t0 = time.perf_counter()
        for k in range(3):
            fn(*compiled_state, *data[k])
        warmup = time.perf_counter() - t0
        # Same start, same batches: the two stay equal up to float rounding.
        check_eager, (check_fn, check_state) = make(), _compiled(args.what)
        for k in range(5):
            update(*check_eager, *data[k])
            check_fn(*check_state, *data[k])
        diff = max(float((p.detach() - q.detach()).abs().max()) for p, q in
                   zip(check_eager[0].parameters(), check_state[0].parameters()))
        times = {"eager": 0.0, "compiled": 0.0}
        for _ in range(args.blocks):
            for name, f, state in (("eager", update, eager_state), ("compiled", fn, compiled_state)):
                t = time.perf_counter()
                for k in range(args.calls):
                    f(*state, *data[k % len(data)])
                times[name] += time.perf_counter() - t
        n = args.blocks * args.calls
        ms = {k: v / n * 1e3 for k, v in times.items()}
        ratio = times["eager"] / times["compiled"]
        out[batch] = ratio
        print(f"batch {batch}: eager {ms['eager']:.2f} ms, compiled {ms['compiled']:.2f} ms per update "
              f"(compile warm-up {warmup:.1f} s; largest parameter difference after 5 updates "
              f"{diff:.1e})", flush=True)
        print(f"ratio eager/compiled batch={batch}: {ratio:.2f}", flush=True)
    return out


if __name__ == "__main__":
    main()
