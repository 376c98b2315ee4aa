"""Reference timing of the same training steps in PyTorch on the CPU.

The networks, batch sizes and update rules match crates/learn (SPEC section 7 and 8): the DQN
on [32, 8, 60, 80] with Adam 1e-3, MSE TD loss and a soft target update; pixel DDPG on
[64, 1, 60, 80] with the critic, actor and both soft updates. The Rust bench
(`cargo bench -p mdrl-learn --bench train_step`) runs this script when PyTorch is importable
and prints the ratio.

    python3 benches/reference/train_step.py [--steps 30] [--threads 2]

Prints one line per measurement: `<label>\t<milliseconds>`, the median call.

    python3 benches/reference/train_step.py --serve [--threads 2]

builds the same networks, warms each measurement up, prints `ready`, then answers each line
`<label>\t<calls>` read from its input with `<label>\t<ms>,<ms>,...`: that many calls, each
timed. The Rust bench uses it to alternate short rounds of its own calls and of these, so that
the two sides of a ratio share the machine's slow and fast minutes (docs/BENCHMARKS.md).
"""

import argparse
import sys
import time

import torch
from torch import nn


def trunk(n: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(n, 32, 8, stride=4), nn.ReLU(),
        nn.Conv2d(32, 64, 4, stride=2), nn.ReLU(),
        nn.Conv2d(64, 64, 3, stride=1), nn.ReLU(),
        nn.Flatten(),
    )


class Dqn(nn.Module):
    def __init__(self, n: int):
        super().__init__()
        self.net = nn.Sequential(trunk(n), nn.Linear(1536, 512), nn.ReLU(), nn.Linear(512, 256), nn.ReLU(), nn.Linear(256, 3))

    def forward(self, x):
        return self.net(x)


class Actor(nn.Module):
    def __init__(self, n: int):
        super().__init__()
        self.net = nn.Sequential(trunk(n), nn.Linear(1536, 200), nn.ReLU(), nn.Linear(200, 200), nn.ReLU(), nn.Linear(200, 2))

    def forward(self, x):
        raw = self.net(x)
        return torch.cat([torch.tanh(raw[:, :1]), torch.sigmoid(raw[:, 1:])], dim=1)


class Critic(nn.Module):
    def __init__(self, n: int):
        super().__init__()
        self.trunk = nn.Sequential(trunk(n), nn.Linear(1536, 200), nn.ReLU())
        self.head = nn.Sequential(nn.Linear(202, 200), nn.ReLU(), nn.Linear(200, 1))

    def forward(self, x, a):
        return self.head(torch.cat([self.trunk(x), a], dim=1))


def soft_update(target: nn.Module, online: nn.Module, tau: float) -> None:
    with torch.no_grad():
        for t, o in zip(target.parameters(), online.parameters()):
            t.mul_(1 - tau).add_(o, alpha=tau)


def timed(label: str, steps: int, f) -> None:
    """Prints the median call in milliseconds, as the Rust bench does."""
    for _ in range(3):
        f()
    calls = calls_ms(steps, f)
    print(f"{label}\t{sorted(calls)[steps // 2]:.2f}", flush=True)


def calls_ms(count: int, f) -> list:
    """`count` calls of `f`, each timed, in milliseconds."""
    calls = []
    for _ in range(count):
        start = time.perf_counter()
        f()
        calls.append((time.perf_counter() - start) * 1000)
    return calls


def serve(measurements: dict) -> None:
    """Answers `<label>\t<calls>` lines from stdin until it closes (see the module's doc)."""
    for f in measurements.values():
        for _ in range(3):
            f()
    print("ready", flush=True)
    for line in sys.stdin:
        label, count = line.rstrip("\n").split("\t")
        calls = calls_ms(int(count), measurements[label])
        print(label + "\t" + ",".join(f"{ms:.4f}" for ms in calls), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--serve", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)

    online, target = Dqn(8), Dqn(8)
    target.load_state_dict(online.state_dict())
    optimizer = torch.optim.Adam(online.parameters(), lr=1e-3, eps=1e-8)
    s, s2 = torch.rand(32, 8, 60, 80), torch.rand(32, 8, 60, 80)
    a, r = torch.randint(0, 3, (32, 1)), torch.rand(32, 1)

    def dqn_step():
        with torch.no_grad():
            y = r + 0.99 * target(s2).max(dim=1, keepdim=True).values
        loss = nn.functional.mse_loss(online(s).gather(1, a), y)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        soft_update(target, online, 0.005)
        return loss.item()

    one = torch.rand(1, 8, 60, 80)

    def dqn_act():
        with torch.no_grad():
            return online(one).argmax().item()

    actor, critic = Actor(1), Critic(1)
    actor_t, critic_t = Actor(1), Critic(1)
    actor_t.load_state_dict(actor.state_dict())
    critic_t.load_state_dict(critic.state_dict())
    opt_a = torch.optim.Adam(actor.parameters(), lr=1e-4, eps=1e-8)
    opt_c = torch.optim.Adam(critic.parameters(), lr=1e-3, eps=1e-8)
    # Names of their own: the DQN's closures read `s`, `s2`, `a` and `r` when they run.
    ds, ds2 = torch.rand(64, 1, 60, 80), torch.rand(64, 1, 60, 80)
    da, dr = torch.rand(64, 2), torch.rand(64, 1)

    def ddpg_step():
        with torch.no_grad():
            y = dr + 0.99 * critic_t(ds2, actor_t(ds2))
        critic_loss = nn.functional.mse_loss(critic(ds, da), y)
        opt_c.zero_grad()
        critic_loss.backward()
        opt_c.step()
        for p in critic.parameters():
            p.requires_grad_(False)
        actor_loss = -critic(ds, actor(ds)).mean()
        opt_a.zero_grad()
        actor_loss.backward()
        opt_a.step()
        for p in critic.parameters():
            p.requires_grad_(True)
        soft_update(actor_t, actor, 0.005)
        soft_update(critic_t, critic, 0.005)

    measurements = {
        "DQN train step (batch 32, n = 8)": dqn_step,
        "DQN act (batch 1, n = 8)": dqn_act,
        "DDPG train step (batch 64, n = 1)": ddpg_step,
    }
    if args.serve:
        serve(measurements)
        return
    for label, f in measurements.items():
        timed(label, args.steps * (10 if "act" in label else 1), f)


if __name__ == "__main__":
    main()
