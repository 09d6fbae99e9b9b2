"""Writing policy folders: ``actors.safetensors`` (plain tensors) and ``card.yaml``."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import yaml
from safetensors.numpy import save_file

from harness.atomic import staged_folder
from harness.policies.actors import expected_layouts
from harness.world.scenario import UAV_NAMES, WorldParams


def write_policy(folder: Path, nets: dict[str, list[tuple[np.ndarray, np.ndarray]]], params: WorldParams,
                 name: str, training: Optional[dict] = None, evaluation: Optional[dict] = None,
                 preset: Optional[str] = None, features: Optional[dict[str, dict]] = None) -> Path:
    """Write a policy folder atomically (a temporary sibling, then a rename).

    ``nets`` maps a network name to its layers (weight (out, in), bias (out,)). A network named
    ``pursuer`` serves all three UAVs; otherwise ``uav_0..2`` each have their own; ``target`` is the
    target's actor. ``features`` maps a network name to the input features it takes after the
    observation (``harness.policies.features``: name, arena, length_scale), recorded in the card.
    """
    folder = Path(folder)
    tensors = {f"{net}.{k}.{part}": np.ascontiguousarray(value, dtype=np.float32)
               for net, layers in nets.items() for k, (w, b) in enumerate(layers)
               for part, value in (("weight", w), ("bias", b))}
    actors = {uav: ("pursuer" if "pursuer" in nets else uav) for uav in UAV_NAMES}
    if "target" in nets:
        actors["target"] = "target"
    networks = {net: {"layers": [int(layers[0][0].shape[1])] + [int(w.shape[0]) for w, _ in layers],
                      "hidden_activation": "relu", "output_activation": "tanh"} for net, layers in nets.items()}
    for net, spec in (features or {}).items():
        networks[net]["features"] = dict(spec)
    card = {
        "name": name,
        "format": "harness-policy/1",
        "preset": preset,
        "preset_params": {"ay_max": params.ay_max, "ax_max": params.ax_max, "laser_range": params.laser_range,
                          "laser_count": params.laser_count},
        "observation": expected_layouts(params),
        "action": {"size": 2, "uav": "(a_x / a_x_max, a_y / a_y_max) in the trajectory frame",
                   "target": "world-frame acceleration / a_tar_max"},
        "actors": actors,
        "networks": networks,
        "training": training or {},
        "evaluation": evaluation or {},
    }
    with staged_folder(folder) as tmp:
        save_file(tensors, str(tmp / "actors.safetensors"))
        (tmp / "card.yaml").write_text(yaml.safe_dump(card, sort_keys=False, width=100))
    return folder


def _features_module(spec: dict):
    import torch

    from harness.policies.features import with_features

    class Features(torch.nn.Module):
        """The actor's fixed input features (harness.policies.features), as the first ONNX layer."""

        def forward(self, obs):
            return with_features(obs, spec["name"], tuple(spec["arena"]), spec["length_scale"], torch)

    return Features()


def torch_mlp(layers: list[tuple[np.ndarray, np.ndarray]], out_activation: str = "tanh", dtype=None,
              hidden_activation: str = "relu"):
    """The actors' network (ReLU or tanh hidden layers, tanh or linear output) as a
    ``torch.nn.Sequential`` of ``Linear`` layers holding copies of ``layers`` ((weight (out, in),
    bias (out,)) arrays)."""
    import torch

    modules = []
    for k, (w, b) in enumerate(layers):
        linear = torch.nn.Linear(w.shape[1], w.shape[0], dtype=dtype)
        with torch.no_grad():
            linear.weight.copy_(torch.as_tensor(np.asarray(w)))
            linear.bias.copy_(torch.as_tensor(np.asarray(b)))
        modules.append(linear)
        if k < len(layers) - 1:
            modules.append(torch.nn.Tanh() if hidden_activation == "tanh" else torch.nn.ReLU())
    if out_activation == "tanh":
        modules.append(torch.nn.Tanh())
    return torch.nn.Sequential(*modules)


def torch_actors(folder: Path) -> dict[str, tuple[object, int]]:
    """Each network of a safetensors policy folder as a torch module taking the observation (its
    input features, if any, as the first layer): ``{net: (module, observation size)}``, in eval mode."""
    import torch

    from harness.policies.actors import check_network_spec, load_actor, read_card, read_tensors
    from harness.policies.features import feature_count

    folder = Path(folder)
    card, tensors = read_card(folder), read_tensors(folder)
    networks = card.get("networks") or {}
    modules = {}
    for net in sorted({name.split(".")[0] for name in tensors}):
        actor = load_actor(tensors, net, folder / "actors.safetensors")
        check_network_spec(actor, networks.get(net), net, folder / "card.yaml")
        model = torch_mlp(list(zip(actor.weights, actor.biases)), actor.output_activation,
                          hidden_activation=actor.hidden_activation)
        spec = (networks.get(net) or {}).get("features")
        inputs = actor.weights[0].shape[1]
        if spec is not None:  # the features are part of the actor: the module takes the observation
            model = torch.nn.Sequential(_features_module(spec), *model)
            inputs -= feature_count(spec["name"])
        modules[net] = (model.eval(), int(inputs))
    return modules


def export_onnx(folder: Path, out: Path) -> list[Path]:
    """Write each network of a policy folder as ``<net>.onnx`` (observation -> action in [-1, 1]) and,
    when ``out`` is another folder, the card beside them: ``out`` is itself a policy folder."""
    import torch

    from harness.policies.actors import read_card

    folder, out = Path(folder), Path(out)
    card = read_card(folder)
    modules = torch_actors(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for net, (model, inputs) in modules.items():
        path = out / f"{net}.onnx"
        example = torch.zeros(1, inputs)
        torch.onnx.export(model, (example,), str(path), input_names=["observation"], output_names=["action"],
                          dynamic_axes={"observation": {0: "batch"}, "action": {0: "batch"}}, dynamo=False)
        written.append(path)
    if out.resolve() != folder.resolve():  # the card beside the models: the folder is itself a policy folder
        exported = dict(card)
        exported["format"] = "harness-policy/1 (onnx)"
        exported["exported_from"] = str(folder)
        (out / "card.yaml").write_text(yaml.safe_dump(exported, sort_keys=False, width=100))
        written.append(out / "card.yaml")
    return written


class TorchFolderPolicy:
    """A safetensors policy folder flown by torch, through the Python-policy protocol
    (``harness.policies.callable``): what a user's own torch policy looks like to the harness, and
    the third kind the equivalence test and ``harness bench policy`` compare. Build one with
    :func:`torch_folder_policy`."""

    def __init__(self, params, folder: Path):
        import torch

        from harness.policies.actors import read_card

        self.torch = torch
        torch.set_num_threads(1)  # one core per worker, as the other kinds
        card = read_card(Path(folder))
        self.name = f"{card.get('name', Path(folder).name)} (torch)"
        self.modules = torch_actors(folder)
        self.actors = [self.modules[card["actors"][uav]][0] for uav in UAV_NAMES]
        target = card["actors"].get("target")
        self.target = self.modules[target][0] if target is not None else None
        if self.target is None:
            self.act_target = None  # no target actor: the scenario or --target flies it

    def act(self, observations):
        with self.torch.no_grad():
            obs = self.torch.as_tensor(np.asarray(observations, dtype=np.float32))
            return self.torch.stack([actor(obs[:, i]) for i, actor in enumerate(self.actors)], dim=1).numpy()

    def act_target(self, observations):
        with self.torch.no_grad():
            return self.target(self.torch.as_tensor(np.asarray(observations, dtype=np.float32))).numpy()


def torch_folder_policy(folder: Path):
    """A factory for ``--policy py:...`` flying ``folder`` with torch: ``make = torch_folder_policy(F)``
    in a module, then ``--policy py:module.py:make``."""
    folder = Path(folder).resolve()
    return lambda params: TorchFolderPolicy(params, folder)
