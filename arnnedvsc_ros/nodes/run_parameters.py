"""The recorder's record of the run's parameters: its own (the runner's parameters file),
merged with what ``plant_simulator``, ``trajectory`` and ``controller`` answer to
``get_parameters`` (in its namespace), validated and stored in the bag as a
``ros__parameters`` preset (custom_data ``arnnedvsc.parameters`` and the MCAP metadata
record ``arnnedvsc``) so ``arnnedvsc resim BAG`` can re-run it.

A mixin of nodes/recorder.py (it writes the node's bag).
"""

from __future__ import annotations

import time
from typing import Any

from rcl_interfaces.srv import GetParameters
from rclpy.parameter import parameter_value_to_python

from arnnedvsc_ros import params
from arnnedvsc_ros.bag.simbag import provenance, store_provenance
from arnnedvsc_ros.params import ParameterError

PEERS = ("plant_simulator", "trajectory", "controller")
PARAMS_TIMEOUT_S = 10.0  # after this, the parameter record is written with what is known


class RunParameters:
    """Asks the peers for their parameters and stores the merged set in the bag."""

    def _ask_parameters(self) -> None:
        pending = [p for p, done in self._answered.items() if not done]
        if not pending or time.monotonic() - self._t0 > PARAMS_TIMEOUT_S:
            self._param_timer.cancel()
            self._save_parameters(final=True)
            return
        for peer in pending:
            client = self._peer_clients[peer]
            if client.service_is_ready() and peer not in self._asked:
                self._asked.add(peer)
                req = GetParameters.Request(names=[p.name for p in params.for_node(peer)])
                client.call_async(req).add_done_callback(
                    lambda fut, peer=peer, names=req.names: self._on_parameters(peer, names,
                                                                                fut))

    def _on_parameters(self, peer: str, names: list[str], fut) -> None:
        try:
            response = fut.result()
        except Exception as exc:
            self.get_logger().warning(f"{peer}: get_parameters failed ({exc})")
            self._asked.discard(peer)
            return
        for name, value in zip(names, response.values, strict=False):
            v = parameter_value_to_python(value)
            if v is not None:
                self.run_values[name] = plain(v)
        self._answered[peer] = True
        self._save_parameters(final=all(self._answered.values()))

    def _save_parameters(self, final: bool = False) -> None:
        """_store_parameters from a callback: not once the bag is closed, and guarded."""
        if self.closed or self.stopped:
            return
        with self._guard():
            self._store_parameters(final)

    def _store_parameters(self, final: bool = False) -> None:
        merged = params.defaults()
        merged.update(self.run_values)
        try:
            values = params.validate(merged)
            # the delay the nodes ran with, not "auto": a re-simulation must not re-decide it
            values["timing.compute_delay"] = params.compute_delay_of(values, ros=True)
            note = ""
        except ParameterError as exc:
            values, note = merged, f"not valid: {exc}"
        answered = [p for p, done in self._answered.items() if done]
        record = provenance(values, "ros", parameters_from="recorder parameters"
                            + (f" + nodes {', '.join(answered)}" if answered else ""),
                            parameters_note=note, namespace=self.get_namespace())
        if final and not self._param_record_written:
            self._param_record_written = True
            store_provenance(self.bag, record)  # MCAP record + custom_data
            missing = [p for p, done in self._answered.items() if not done]
            if missing:
                self.get_logger().warning("no parameters from " + ", ".join(missing)
                                          + ": the recorded set uses the recorder's own")
        else:
            from arnnedvsc_ros.bag.simbag import CUSTOM_PREFIX

            for key, value in record.items():
                self.bag.set_custom_data(CUSTOM_PREFIX + key, value)


def plain(value: Any) -> Any:
    """A parameter value as plain YAML-able Python (arrays and tuples as lists)."""
    if hasattr(value, "tolist") and not isinstance(value, str | bytes):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    return value
