"""Networks of K members stacked: each layer holds K copies of its parameters, [K, ...], and
computes every member's rows with one batched matmul (rlpipe/members.py lays the rows out
member-major). `stack_members` turns K plain networks into one of these; `nn.Linear`,
`NoisyLinear`, the Nature CNN and recurrent cells have their stacked forms here. The timings behind
their forms: docs/implementation.md, "Stacked CNN members", "Recurrent cells of several members",
"Stacked MLPs under compile".
"""

from __future__ import annotations

import copy

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torch.func import functional_call
from torchrl.envs import ExplorationType
from torchrl.envs.utils import exploration_type
from torchrl.modules import GRUModule, LSTMModule, NoisyLinear


def member_affine(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """K affine maps at once (`weight` [K, out, in], `bias` [K, out]) on member-major input: [K, M, in]
    as it is, any other [K * M, ..., in] viewed as [K, -1, in] and back. One `baddbmm`."""
    members = weight.shape[0]
    if x.dim() == 3 and x.shape[0] == members:
        return torch.baddbmm(bias.unsqueeze(1), x, weight.transpose(1, 2))
    out = torch.baddbmm(bias.unsqueeze(1), x.reshape(members, -1, x.shape[-1]), weight.transpose(1, 2))
    return out.reshape(*x.shape[:-1], out.shape[-1])


class StackedLinear(nn.Module):
    """K independent `nn.Linear` layers: `weight` [K, out, in], `bias` [K, out], so member k's slice
    is exactly an `nn.Linear`'s parameters (its state dict loads into the solo network).

    TorchRL's `MultiAgentMLP(share_params=False)` does the same with `vmap` over an agent dim at -2;
    here the member dim leads every batch (time stays last for the value estimators) and one
    `baddbmm` does the work. Input [K, M, in] is used as it is; any other member-major input
    ([K * M, ..., in]) is viewed as [K, -1, in] and back."""

    member_parameters = ("weight", "bias")  # carry the leading member dim (`_stacked_keys`)

    def __init__(self, linears: list[nn.Linear]):
        super().__init__()
        self.weight = nn.Parameter(torch.stack([layer.weight.detach() for layer in linears]))
        self.bias = nn.Parameter(torch.stack([layer.bias.detach() for layer in linears]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return member_affine(x, self.weight, self.bias)

    def extra_repr(self) -> str:
        k, out_features, in_features = self.weight.shape
        return f"members={k}, in_features={in_features}, out_features={out_features}"


class StackedNoisyLinear(nn.Module):
    """K independent TorchRL `NoisyLinear` layers (factorised Gaussian noise, Fortunato et al.
    2018): each of weight_mu, weight_sigma, bias_mu, bias_sigma and the noise buffers gets a
    leading member dim, and `reset_noise` draws every member's own factorised noise at once. Like
    `NoisyLinear`, the noise is used only under TorchRL's RANDOM exploration type (collection, the
    loss); evaluation (DETERMINISTIC) uses the means."""

    member_parameters = ("weight_mu", "weight_sigma", "bias_mu", "bias_sigma", "weight_epsilon", "bias_epsilon")

    def __init__(self, layers: list[NoisyLinear]):
        super().__init__()
        for name in ("weight_mu", "weight_sigma", "bias_mu", "bias_sigma"):
            setattr(self, name, nn.Parameter(torch.stack([getattr(layer, name).detach() for layer in layers])))
        for name in ("weight_epsilon", "bias_epsilon"):
            self.register_buffer(name, torch.stack([getattr(layer, name) for layer in layers]))

    def reset_noise(self) -> None:
        k, out_features, in_features = self.weight_mu.shape
        noise_in, noise_out = (x.sign() * x.abs().sqrt() for x in (torch.randn(k, in_features),
                                                                     torch.randn(k, out_features)))
        self.weight_epsilon.copy_(noise_out.unsqueeze(2) * noise_in.unsqueeze(1))
        self.bias_epsilon.copy_(noise_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        weight, bias = self.weight_mu, self.bias_mu
        if exploration_type() is ExplorationType.RANDOM:
            weight = weight + self.weight_sigma * self.weight_epsilon
            bias = bias + self.bias_sigma * self.bias_epsilon
        return member_affine(x, weight, bias)


class StackedConv2d(nn.Module):
    """K independent `nn.Conv2d` layers (no padding or dilation): `weight` [K, out, in, kh, kw] and
    `bias` [K, out], member k's slice an `nn.Conv2d`'s parameters. Its input is laid out channel-
    grouped, [M, K * in, H, W] (`StackedNatureCNN`), and one grouped convolution (groups=K, the
    weights viewed [K * out, ...]) computes every member with its own filters."""

    member_parameters = ("weight", "bias")

    def __init__(self, convs: list[nn.Conv2d]):
        super().__init__()
        first = convs[0]
        if first.padding != (0, 0) or first.dilation != (1, 1) or first.groups != 1:
            raise NotImplementedError("stacked convolutions: no padding, dilation or groups")
        self.stride = first.stride
        self.weight = nn.Parameter(torch.stack([c.weight.detach() for c in convs]))
        self.bias = nn.Parameter(torch.stack([c.bias.detach() for c in convs]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        k = self.weight.shape[0]
        return nn.functional.conv2d(x, self.weight.flatten(0, 1), self.bias.flatten(), self.stride, groups=k)

    def member(self, x: torch.Tensor, m: int) -> torch.Tensor:
        return nn.functional.conv2d(x, self.weight[m], self.bias[m], self.stride)


class StackedNatureCNN(nn.Module):
    """K independent `NatureCNN`s (rlpipe/networks.py): `StackedConv2d`s and a `StackedLinear` (the
    512-unit layer, one `baddbmm` for all members). The convolutions run member by member with each
    member's weight slices (`mode="loop"`). `mode="grouped"` lays the member-major batch
    [K * M, C, H, W] out once as [M, K * C, H, W] and runs each conv as one grouped convolution over
    every member's channels; on the CPU that was the slower, forward and backward, while the loop
    kept up with K separate networks (`python benchmarks/cnn_members.py`)."""

    mode = "loop"

    def __init__(self, nets: list[nn.Module]):
        super().__init__()
        first = nets[0]
        self.members, self.out_features = len(nets), first.out_features
        self.convs = nn.Sequential(*[StackedConv2d([n.convs[i] for n in nets]) if isinstance(layer, nn.Conv2d)
                                     else layer for i, layer in enumerate(first.convs)])
        self.linear = StackedLinear([n.linear for n in nets])

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        k = self.members
        lead, (c, h, w) = frames.shape[:-3], frames.shape[-3:]
        x = frames.reshape(k, -1, c, h, w).to(torch.float32) / 255.0  # [K, M, C, H, W]
        if self.mode == "loop":
            outs = []
            for m in range(k):
                y = x[m]
                for layer in self.convs:
                    y = layer.member(y, m) if isinstance(layer, StackedConv2d) else layer(y)
                outs.append(y.flatten(1))
            flat = torch.stack(outs)  # [K, M, F]
        else:
            y = self.convs(x.transpose(0, 1).reshape(x.shape[1], k * c, h, w))  # [M, K * 64, 7, 7]
            flat = y.reshape(y.shape[0], k, -1).transpose(0, 1)  # [K, M, F]: each member's channels in order
        return torch.relu(self.linear(flat)).reshape(*lead, -1)


class StackedRNNParameters(nn.Module):
    """The K members' `nn.LSTM` / `nn.GRU` parameters, stacked [K, ...] under the cell's own names
    (weight_ih_l0, ...): member k's slices are that cell's state dict."""


class MembersRNNStep(nn.Module):
    """What `nn.LSTM`/`nn.GRU` compute (batch first, PyTorch's gate order and equations), for K
    members at once from their stacked weights: one `baddbmm` per gate matrix and layer. Used
    for the cell's single steps (collection, evaluation), where the rows need no splitting.

    Written out rather than `torch.vmap` over TorchRL's python-based `LSTM`/`GRU` (made for vmap)
    with `functional_call`: that gives the same numbers but costs several times as much per step,
    paid in every policy call."""

    def __init__(self, weights: StackedRNNParameters, kind: str, num_layers: int):
        super().__init__()
        self.kind, self.num_layers = kind, num_layers
        object.__setattr__(self, "weights", weights)  # read at every call: the trainer's current weights

    def _layer(self, x, h, c, layer):  # x [K, M, in], h and c [K, M, H]
        w = self.weights

        def affine(inp, kind):
            bias = getattr(w, f"bias_{kind}_l{layer}", None)
            weight = getattr(w, f"weight_{kind}_l{layer}").transpose(1, 2)
            return torch.bmm(inp, weight) if bias is None else torch.baddbmm(bias.unsqueeze(1), inp, weight)

        gates_x, gates_h = affine(x, "ih"), affine(h, "hh")
        if self.kind == "gru":
            r_x, z_x, n_x = gates_x.chunk(3, -1)
            r_h, z_h, n_h = gates_h.chunk(3, -1)
            r, z = torch.sigmoid(r_x + r_h), torch.sigmoid(z_x + z_h)
            n = torch.tanh(n_x + r * n_h)
            return (1 - z) * n + z * h, None
        i, f, g, o = (gates_x + gates_h).chunk(4, -1)
        c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
        return torch.sigmoid(o) * torch.tanh(c), c

    def forward(self, input, hx):  # input [K * M, T, in]; hx: [layers, K * M, H] (a pair for the LSTM)
        members = self.weights.weight_ih_l0.shape[0]
        h_all, c_all = hx if self.kind == "lstm" else (hx, None)
        h = [x.reshape(members, -1, x.shape[-1]) for x in h_all.unbind(0)]
        c = [x.reshape(members, -1, x.shape[-1]) for x in c_all.unbind(0)] if c_all is not None else [None] * len(h)
        x_steps = input.reshape(members, -1, *input.shape[1:]).unbind(2)
        outputs = []
        for x in x_steps:
            for layer in range(self.num_layers):
                h[layer], c[layer] = self._layer(x, h[layer], c[layer], layer)
                x = h[layer]
            outputs.append(x)
        y = torch.stack(outputs, 2).reshape(input.shape[0], input.shape[1], -1)
        h_out = torch.stack([x.reshape(-1, x.shape[-1]) for x in h])
        if self.kind == "gru":
            return y, h_out
        return y, (h_out, torch.stack([x.reshape(-1, x.shape[-1]) for x in c]))


class StackedRecurrent(TensorDictModuleBase):
    """K independent TorchRL `LSTMModule`s or `GRUModule`s (a recurrent actor's cell), their
    weights stacked [K, ...] under the cell's own names.

    - Single steps (collection, evaluation): one call of a copy of the cell whose `nn.LSTM`/`nn.GRU`
      is `MembersRNNStep`, every member's rows with its own weights in batched matmuls.
    - TorchRL's recurrent mode (the loss re-running segments): each member's rows through the cell
      with that member's weight slices (`torch.func.functional_call`), one member after another.
      There TorchRL splits each row at its episode starts and packs the pieces into one
      `nn.LSTM`/`nn.GRU` call, which takes no stacked weights and would mix members' rows.
    Either way each member computes what its own cell would: its hidden states, its resets at
    episode starts. (The steps' matmuls are not `nn.GRU`'s kernel: equal to float rounding.)"""

    def __init__(self, cells: list[LSTMModule | GRUModule]):
        super().__init__()
        template = cells[0]
        self.rnn_name = "lstm" if isinstance(template, LSTMModule) else "gru"
        self.members = len(cells)
        self.in_keys, self.out_keys = list(template.in_keys), list(template.out_keys)
        rnn = getattr(template, self.rnn_name)
        if rnn.bidirectional or rnn.proj_size or not rnn.batch_first:
            raise NotImplementedError("stacked recurrent cells: unidirectional, batch-first, without projections")
        stacked = StackedRNNParameters()
        for name, _ in rnn.named_parameters():
            setattr(stacked, name, nn.Parameter(torch.stack([getattr(getattr(c, self.rnn_name), name).detach()
                                                             for c in cells])))
        setattr(self, self.rnn_name, stacked)  # state-dict keys: the one-seed cell's ("lstm.weight_ih_l0")
        self.member_parameters = tuple(f"{self.rnn_name}.{name}" for name, _ in stacked.named_parameters())
        # Not submodules: they lend their structure (the weights come from `stacked` at every call).
        step_cell = copy.deepcopy(template)
        setattr(step_cell, self.rnn_name, MembersRNNStep(stacked, self.rnn_name, rnn.num_layers))
        object.__setattr__(self, "template", template)
        object.__setattr__(self, "step_cell", step_cell)

    def make_tensordict_primer(self):
        return self.template.make_tensordict_primer()

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if tensordict.shape[0] % self.members:
            raise ValueError(f"a member-major batch of {self.members} members, got batch size {tensordict.shape}")
        if not self.template.recurrent_mode:
            return self.step_cell(tensordict)
        stacked = dict(getattr(self, self.rnn_name).named_parameters())
        outs = []
        for k, rows in enumerate(tensordict.chunk(self.members, 0)):
            params = {f"{self.rnn_name}.{name}": p[k] for name, p in stacked.items()}
            outs.append(functional_call(self.template, params, (rows,)).select(*self.out_keys))
        return tensordict.update(torch.cat(outs, 0))


class MemberMajorSequential(nn.Sequential):
    """A stacked `nn.Sequential` (an MLP): its input is viewed as [K, M, in] once and its output
    back once, so the layers inside chain 3-D batched matmuls. (With a view per layer instead,
    `torch.compile`'s CPU code ran slower than eager.) The stacked network's class is swapped to
    this one, not wrapped: the state-dict keys stay those of the one-seed network, and it pickles
    (worker processes receive the policy)."""

    members: int

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = super().forward(x.reshape(self.members, -1, x.shape[-1]))
        return out.reshape(*x.shape[:-1], out.shape[-1])


def _stack_layers(modules: list[nn.Module]) -> nn.Module:
    first = modules[0]
    if hasattr(type(first), "stack_members"):  # a module with parameters of its own stacks itself
        return type(first).stack_members(modules)
    if isinstance(first, NoisyLinear):  # before nn.Linear, its base class: its weight is a noisy property
        return StackedNoisyLinear(modules)
    if isinstance(first, nn.Linear):
        return StackedLinear(modules)
    if isinstance(first, nn.RNNBase):  # TorchRL's LSTMModule/GRUModule stack as a whole (StackedRecurrent)
        raise NotImplementedError("a bare recurrent layer has no stacked form")
    if any(True for _ in first.parameters(recurse=False)):
        raise NotImplementedError(f"{type(first).__name__} has parameters of its own and no stacked form")
    for name, _ in first.named_children():
        setattr(first, name, _stack_layers([getattr(m, name) for m in modules]))
    return first


def stack_members(modules: list[nn.Module]) -> nn.Module:
    """One module computing K independently initialised copies of `modules[0]`'s architecture: every
    `nn.Linear` becomes a `StackedLinear` of the K copies' layers; parameter-free layers are shared.
    TensorDict modules and containers keep their structure; each `nn.Sequential` network inside
    them becomes a `MemberMajorSequential`. The result has the same state-dict keys as each copy,
    with a leading member dim on every parameter."""
    if len(modules) == 1:
        return modules[0]
    first = modules[0]
    if isinstance(first, LSTMModule | GRUModule):
        return StackedRecurrent(modules)
    if isinstance(first, TensorDictModuleBase | nn.ModuleDict | nn.ModuleList):
        for name, _ in first.named_children():
            setattr(first, name, stack_members([getattr(m, name) for m in modules]))
        return first
    network = _stack_layers(modules)
    if type(network) is nn.Sequential:
        network.__class__ = MemberMajorSequential
        network.members = len(modules)
    return network  # other networks (e.g. A2C's Gaussian heads) view each StackedLinear's input
