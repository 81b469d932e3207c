"""The nodes the browser tool drives: their Trigger services and their parameters, with deadlines.

Used from tasks of the UI node's executor (``executor.create_task``): every wait yields to
the executor, none blocks it. Parameters go through rclpy's own
:class:`rclpy.parameter_client.AsyncParameterClient`, one per node, made on first use and
kept (as are the Trigger clients), so a later call does not wait for discovery again.
Every failure (service missing, no answer in time, refused) is an
:class:`~swarm_ui.actions.ActionError`, which the page shows beside its action.
"""
from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from rclpy.client import Client
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future
from std_srvs.srv import Trigger

from swarm_ui.actions import ActionError

SERVICE_TIMEOUT = 10.0
"""Wall seconds to wait for a service of the driven nodes (discovery and answer together)."""
POLL = 0.02
"""Wall seconds between two looks at a service or an answer."""


class RemoteNodes:
    """Trigger services and parameters of the nodes ``names`` maps roles to (``{"sim": "swarm_sim", ...}``).

    Args:
        node: the node whose clients these are (and whose executor runs the calling tasks).
        names: node name (without the leading ``/``) by role.
        timeout: wall seconds each call may take, discovery included.
    """

    def __init__(self, node: Node, names: Mapping[str, str], *, timeout: float = SERVICE_TIMEOUT):
        self._node = node
        self._names = dict(names)
        self._timeout = timeout
        self._triggers: dict[str, Client] = {}
        self._parameters: dict[str, AsyncParameterClient] = {}

    def name(self, role: str) -> str:
        """The node's full name, ``/swarm_sim``."""
        return f"/{self._names[role]}"

    async def trigger(self, role: str, service: str) -> str:
        """Call ``/<node>/<service>`` (std_srvs/Trigger); its message, or ActionError with it."""
        name = f"{self.name(role)}/{service}"
        client = self._triggers.get(name)
        if client is None:
            client = self._triggers[name] = self._node.create_client(Trigger, name)
        deadline = time.monotonic() + self._timeout
        await self._until(client.service_is_ready, deadline, name, "service not available")
        response = await self._answer(client.call_async(Trigger.Request()), deadline, name)
        if not response.success:
            raise ActionError(service, response.message)
        return response.message

    async def set_parameters(self, role: str, values: Mapping[str, Any]) -> None:
        """Set ``values`` (name -> Python value) on the node; ActionError naming the first one refused."""
        client, deadline = await self._parameter_client(role)
        future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        response = await self._answer(future, deadline, f"{self.name(role)}/set_parameters")
        for key, result in zip(values, response.results):
            if not result.successful:
                raise ActionError(key, result.reason or f"{self._names[role]} refused {key}")

    async def get_parameters(self, role: str, names: list[str]) -> dict[str, Any]:
        """The node's parameters ``names`` as Python values (None: not set)."""
        client, deadline = await self._parameter_client(role)
        response = await self._answer(client.get_parameters(names), deadline, f"{self.name(role)}/get_parameters")
        return {k: parameter_value_to_python(v) for k, v in zip(names, response.values)}

    # ------------------------------------------------------------ waiting

    async def _parameter_client(self, role: str) -> tuple[AsyncParameterClient, float]:
        client = self._parameters.get(role)
        if client is None:
            client = self._parameters[role] = AsyncParameterClient(self._node, self.name(role))
        deadline = time.monotonic() + self._timeout
        await self._until(client.services_are_ready, deadline, f"{self.name(role)} parameter services",
                          "not available")
        return client, deadline

    async def _until(self, ready, deadline: float, name: str, problem: str) -> None:
        while not ready():
            if time.monotonic() > deadline:
                raise ActionError(name, f"{problem} within {self._timeout:g} s")
            await sleep(self._node, POLL)

    async def _answer(self, future: Future, deadline: float, name: str):
        while not future.done():
            if time.monotonic() > deadline:
                future.cancel()
                raise ActionError(name, f"no answer within {self._timeout:g} s")
            await sleep(self._node, POLL)
        return future.result()


async def sleep(node: Node, seconds: float) -> None:
    """Yield to ``node``'s executor for about ``seconds`` (wall) inside a task."""
    future: Future = Future()
    timer = node.create_timer(seconds, lambda: future.done() or future.set_result(None))
    try:
        await future
    finally:
        node.destroy_timer(timer)
