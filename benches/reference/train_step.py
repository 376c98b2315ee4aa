"""Reference timing of the same training steps in PyTorch on the CPU.

The networks, batch sizes and update rules match crates/learn (SPEC section 7 and 8): the DQN
on [32, 8, 60, 80] with Adam 1e-3, MSE TD loss and a soft target update; pixel DDPG on
[64, 1, 60, 80] with the critic, actor and both soft updates. The Rust bench
(`cargo bench -p mdrl-learn --bench train_step`) runs this script when PyTorch is importable
and prints the ratio.

    python3 benches/reference/train_step.py [--steps 30] [--threads 2]

Prints one line per measurement: `<label>\t<milliseconds>`, the median call.
"""

import argparse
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
    calls = []
    for _ in range(steps):
        start = time.perf_counter()
        f()
        calls.append((time.perf_counter() - start) * 1000)
    print(f"{label}\t{sorted(calls)[steps // 2]:.2f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--threads", type=int, default=2)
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

    timed("DQN train step (batch 32, n = 8)", args.steps, dqn_step)
    one = torch.rand(1, 8, 60, 80)

    def dqn_act():
        with torch.no_grad():
            return online(one).argmax().item()

    timed("DQN act (batch 1, n = 8)", args.steps * 10, dqn_act)

    actor, critic = Actor(1), Critic(1)
    actor_t, critic_t = Actor(1), Critic(1)
    actor_t.load_state_dict(actor.state_dict())
    critic_t.load_state_dict(critic.state_dict())
    opt_a = torch.optim.Adam(actor.parameters(), lr=1e-4, eps=1e-8)
    opt_c = torch.optim.Adam(critic.parameters(), lr=1e-3, eps=1e-8)
    s, s2 = torch.rand(64, 1, 60, 80), torch.rand(64, 1, 60, 80)
    a, r = torch.rand(64, 2), torch.rand(64, 1)

    def ddpg_step():
        with torch.no_grad():
            y = r + 0.99 * critic_t(s2, actor_t(s2))
        critic_loss = nn.functional.mse_loss(critic(s, a), y)
        opt_c.zero_grad()
        critic_loss.backward()
        opt_c.step()
        for p in critic.parameters():
            p.requires_grad_(False)
        actor_loss = -critic(s, actor(s)).mean()
        opt_a.zero_grad()
        actor_loss.backward()
        opt_a.step()
        for p in critic.parameters():
            p.requires_grad_(True)
        soft_update(actor_t, actor, 0.005)
        soft_update(critic_t, critic, 0.005)

    timed("DDPG train step (batch 64, n = 1)", args.steps, ddpg_step)


if __name__ == "__main__":
    main()
