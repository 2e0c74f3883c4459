"""The DAC update of nspg's `bench update`, written in PyTorch, for the tch-vs-PyTorch ratio.

Usage: python torch_dac.py ITERS THREADS [visual BATCH]  → prints {"ms_per_update": median}.
Same networks (ε-net and 10-head critic ensemble, 4×256 Mish, Fourier time features), batch 256,
T = 5 VP schedule, 10 target samples, AdamW with global-norm clipping, obs 17 / act 6.
`visual`: each network (actor, critic and their EMA targets) gets FQL's impala_small encoder on
64×64×9 uint8 frames (act 5), each state encoded once per network, as nspg's pixel agent.
"""
import json
import math
import sys
import time

import torch

ITERS, THREADS = int(sys.argv[1]), int(sys.argv[2])
VISUAL = len(sys.argv) > 3 and sys.argv[3] == "visual"
torch.set_num_threads(THREADS)
torch.manual_seed(0)
OBS, ACT, B, H, T, HID = 17, 6, 256, 10, 5, [256, 256, 256, 256]
if VISUAL:
    OBS, ACT, B = 512, 5, int(sys.argv[4])


class Impala(torch.nn.Module):
    """impala_small: 3 stacks (16, 32, 32) of conv, max-pool 3/2, one residual block; Dense 512 + GELU."""

    def __init__(self, cin=9):
        super().__init__()
        self.stacks = torch.nn.ModuleList()
        for c in (16, 32, 32):
            self.stacks.append(torch.nn.ModuleList([torch.nn.Conv2d(cin, c, 3, padding=1),
                                                    torch.nn.Conv2d(c, c, 3, padding=1), torch.nn.Conv2d(c, c, 3, padding=1)]))
            cin = c
        self.dense = torch.nn.Linear(8 * 8 * 32, 512)

    def forward(self, x):
        h = (x.float() / 255.0).permute(0, 3, 1, 2)
        for conv, r0, r1 in self.stacks:
            # Flax's 'SAME' on even sizes (64, 32, 16): one -inf on the high side, as nspg pools.
            h = torch.nn.functional.max_pool2d(conv(h), 3, 2, 0, ceil_mode=True)
            h = h + r1(torch.relu(r0(torch.relu(h))))
        h = torch.relu(h).permute(0, 2, 3, 1).flatten(1)
        return torch.nn.functional.gelu(self.dense(h), approximate="tanh")

betas = [0.0] + [1 - math.exp(-0.1 / T - 0.5 * (10 - 0.1) * (2 * t - 1) / T**2) for t in range(1, T + 1)]
alphas = [1 - b for b in betas]
ah = []
acc = 1.0
for a in alphas:
    acc *= a
    ah.append(acc)
ah_t = torch.tensor(ah)


def mlp(i, hid, o):
    layers, d = [], i
    for h in hid:
        layers += [torch.nn.Linear(d, h), torch.nn.Mish()]
        d = h
    layers.append(torch.nn.Linear(d, o))
    return torch.nn.Sequential(*layers)


class EpsNet(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.freqs = torch.exp(-torch.arange(8) * math.log(10000) / 7).unsqueeze(0)
        self.time = torch.nn.Sequential(torch.nn.Linear(16, 32), torch.nn.Mish(), torch.nn.Linear(32, 32))
        self.net = mlp(OBS + ACT + 32, HID, ACT)

    def forward(self, s, x, t):
        arg = t.float() @ self.freqs
        return self.net(torch.cat([s, x, self.time(torch.cat([arg.cos(), arg.sin()], 1))], 1))


class Critic(torch.nn.Module):
    def __init__(self):
        super().__init__()
        dims = [OBS + ACT] + HID + [1]
        self.w = torch.nn.ParameterList([torch.nn.Parameter(torch.randn(H, a, b) * 0.05) for a, b in zip(dims, dims[1:])])
        self.b = torch.nn.ParameterList([torch.nn.Parameter(torch.zeros(H, 1, b)) for b in dims[1:]])

    def forward(self, s, a):
        h = torch.cat([s, a], 1).unsqueeze(0).expand(H, -1, -1)
        for i, (w, b) in enumerate(zip(self.w, self.b)):
            h = torch.baddbmm(b, h, w)
            if i + 1 < len(self.w):
                h = torch.nn.functional.mish(h)
        return h.squeeze(-1)


def sample(net, s):
    x = torch.randn(s.shape[0], ACT)
    for t in range(T, 0, -1):
        tt = torch.full((s.shape[0], 1), float(t))
        eps = net(s, x, tt)
        x0 = ((x - math.sqrt(1 - ah[t]) * eps) / math.sqrt(ah[t])).clamp(-1, 1)
        mean = (math.sqrt(ah[t - 1]) * betas[t] * x0 + math.sqrt(alphas[t]) * (1 - ah[t - 1]) * x) / (1 - ah[t])
        x = mean + (math.sqrt(betas[t]) * torch.randn_like(x) if t > 1 else 0)
    return x


actor, actor_t, critic, critic_t = EpsNet(), EpsNet(), Critic(), Critic()
enc = [Impala() if VISUAL else torch.nn.Identity() for _ in range(4)]
enc_a, enc_at, enc_c, enc_ct = enc
actor_t.load_state_dict(actor.state_dict())
critic_t.load_state_dict(critic.state_dict())
enc_at.load_state_dict(enc_a.state_dict())
enc_ct.load_state_dict(enc_c.state_dict())
for p in list(actor_t.parameters()) + list(critic_t.parameters()) + list(enc_at.parameters()) + list(enc_ct.parameters()):
    p.requires_grad_(False)
params_a = list(actor.parameters()) + list(enc_a.parameters())
params_c = list(critic.parameters()) + list(enc_c.parameters())
opt_a = torch.optim.AdamW(params_a, lr=3e-4, weight_decay=1e-4)
opt_c = torch.optim.AdamW(params_c, lr=3e-4, weight_decay=1e-4)

N = 4096
S, A = torch.randn(N, OBS), torch.rand(N, ACT) * 1.98 - 0.99
R, S2 = torch.rand(N), torch.randn(N, OBS)


def batch():
    if VISUAL:
        frames = lambda: torch.randint(0, 256, (B, 64, 64, 9), dtype=torch.uint8)
        return frames(), torch.rand(B, ACT) * 1.98 - 0.99, torch.rand(B) - 1, frames()
    idx = torch.randint(0, N, (B,))
    return S[idx], A[idx], R[idx], S2[idx]


def update(b):
    obs, a, r, obs2 = b
    with torch.no_grad():
        s_rep = enc_at(obs2).repeat_interleave(10, 0)
        sc_rep = enc_ct(obs2).repeat_interleave(10, 0)
        q = critic_t(sc_rep, sample(actor_t, s_rep)).view(H, B, 10).mean(2)
        y = r + 0.99 * (q.mean(0) - q.std(0, unbiased=False))
    loss_c = ((critic(enc_c(obs), a) - y.unsqueeze(0)) ** 2).mean()
    opt_c.zero_grad()
    loss_c.backward()
    torch.nn.utils.clip_grad_norm_(params_c, 1.0)
    opt_c.step()
    with torch.no_grad():
        for pt, p in zip(list(critic_t.parameters()) + list(enc_ct.parameters()), params_c):
            pt.mul_(0.995).add_(0.005 * p)
        s_ct = enc_ct(obs)
    s = enc_a(obs)
    k = torch.randint(1, T + 1, (B, 1))
    eps = torch.randn(B, ACT)
    x = ah_t[k].sqrt() * a + (1 - ah_t[k]).sqrt() * eps
    xg = x.detach().requires_grad_(True)
    g = torch.autograd.grad(critic_t(s_ct, xg).mean(0).sum(), xg)[0]
    with torch.no_grad():
        g = g / (critic_t(s_ct, a).abs().mean() + 1e-6)
    eps_hat = actor(s, x, k)
    loss_a = ((eps_hat - eps) ** 2).mean() + ((1 - ah_t[k]).sqrt() * g * eps_hat).mean()
    opt_a.zero_grad()
    loss_a.backward()
    torch.nn.utils.clip_grad_norm_(params_a, 1.0)
    opt_a.step()
    return loss_c.item() + loss_a.item()


times = []
WARMUP = 1 if VISUAL else 3
for i in range(WARMUP + ITERS):
    b = batch()
    t0 = time.perf_counter()
    update(b)
    if i >= WARMUP:
        times.append((time.perf_counter() - t0) * 1e3)
times.sort()
print(json.dumps({"ms_per_update": times[len(times) // 2]}))
