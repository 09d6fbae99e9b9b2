"""Actors as ONNX models, run by onnxruntime (CPU, one thread: a worker process is one core).

An ONNX actor maps ``observation`` float32 ``[N, size]`` to ``action`` float32 ``[N, 2]`` in
[-1, 1], the batch dimension free (symbolic or -1). ``harness policy export-onnx`` writes such
models (the input features of the safetensors actor, if any, are inside the model: the ONNX model
takes the scenario's observation as it is). A policy folder holding ``card.yaml`` and
``<net>.onnx`` for each network the card's ``actors`` names (``pursuer.onnx`` shared by the three
UAVs, or ``uav_0.onnx`` .. ``uav_2.onnx``, and optionally ``target.onnx``) flies like a safetensors
folder; so does a bare ``.onnx`` file, as the three UAVs' shared actor.

The model's one input and one output are checked against the scenario's observation on load, with
one-line errors naming the file and what differs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.policies.errors import PolicyError

ONNX_FLOAT = "tensor(float)"


def _session(path: Path):
    try:
        import onnxruntime as ort
    except ImportError:  # a runtime dependency; a broken install says so in one line
        raise PolicyError(f"{path}: onnxruntime is not installed (pip install onnxruntime)") from None
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.log_severity_level = 3
    try:
        return ort.InferenceSession(str(path), sess_options=options, providers=["CPUExecutionProvider"])
    except Exception as error:  # onnxruntime raises its own types for files that are not models
        raise PolicyError(f"{path}: not an ONNX model onnxruntime can run "
                          f"({str(error).splitlines()[0][:160]})") from None


def _fixed(dim) -> int | None:
    return dim if isinstance(dim, int) and dim > 0 else None


class OnnxActor:
    """One ONNX actor: ``actor(obs [N, size]) -> actions [N, 2]`` (float32), checked on load."""

    def __init__(self, path: Path, size: int, role: str):
        path = Path(path)
        self.path = path
        self.session = _session(path)
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if len(inputs) != 1 or len(outputs) != 1:
            raise PolicyError(f"{path}: expected one input (observation) and one output (action); the model has "
                              f"inputs {[i.name for i in inputs]} and outputs {[o.name for o in outputs]}")
        source, sink = inputs[0], outputs[0]
        for kind, tensor in (("input", source), ("output", sink)):
            if tensor.type != ONNX_FLOAT:
                raise PolicyError(f"{path}: {kind} {tensor.name!r} is {tensor.type}; expected {ONNX_FLOAT} (float32)")
            if len(tensor.shape) != 2:
                raise PolicyError(f"{path}: {kind} {tensor.name!r} has shape {tensor.shape}; expected [batch, "
                                  f"{size if kind == 'input' else 2}]")
        if _fixed(source.shape[1]) != size:
            raise PolicyError(f"{path}: input {source.name!r} takes {source.shape[1]} values per row; the scenario's "
                              f"{role} observation has {size}")
        if _fixed(sink.shape[1]) not in (2, None):
            raise PolicyError(f"{path}: output {sink.name!r} gives {sink.shape[1]} values per row; an action is 2")
        batch = _fixed(source.shape[0])
        if batch not in (None, 1):
            raise PolicyError(f"{path}: input {source.name!r} has a fixed batch of {batch}; export it with a free "
                              "batch dimension (or a batch of 1, run row by row)")
        self.input_name, self.output_name = source.name, sink.name
        self.size, self.role = size, role
        self.batch_free = batch is None
        probe = self(np.zeros((1 if not self.batch_free else 2, size), dtype=np.float32))
        if probe.shape[1] != 2:
            raise PolicyError(f"{path}: output {sink.name!r} gives {probe.shape[1]} values per row; an action is 2")

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(obs, dtype=np.float32)
        if self.batch_free:
            (y,) = self.session.run([self.output_name], {self.input_name: x})
        else:  # a model exported with a fixed batch runs row by row
            y = np.concatenate([self.session.run([self.output_name], {self.input_name: x[k:k + 1]})[0]
                                for k in range(len(x))]) if len(x) else np.zeros((0, 2), np.float32)
        return np.asarray(y, dtype=np.float32)

    @property
    def input_size(self) -> int:
        return self.size

    def __getstate__(self):  # an InferenceSession does not pickle: a copy reopens the file
        return {"path": self.path, "size": self.size, "role": self.role}

    def __setstate__(self, state):
        self.__init__(state["path"], state["size"], state["role"])
