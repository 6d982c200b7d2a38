"""Networks: PyTorch-compatible LSTM, the SWAQ actor, MLP baseline, critics."""

from swaqjax.networks.critic import MLPCritic, RecurrentCritic
from swaqjax.networks.lstm import (
    LSTMCarry,
    LSTMCell,
    ScannedLSTM,
    from_torch_state_dict,
    lstm_step,
    reset_carry,
    to_torch_state_dict,
    zero_carry,
)
from swaqjax.networks.swaq import (
    ActorOutput,
    MLPActor,
    RecurrentActor,
    TorchDense,
    deployed_params,
    is_decoder_name,
)

__all__ = [
    "ActorOutput",
    "LSTMCarry",
    "LSTMCell",
    "MLPActor",
    "MLPCritic",
    "RecurrentActor",
    "RecurrentCritic",
    "ScannedLSTM",
    "TorchDense",
    "deployed_params",
    "from_torch_state_dict",
    "is_decoder_name",
    "lstm_step",
    "reset_carry",
    "to_torch_state_dict",
    "zero_carry",
]
