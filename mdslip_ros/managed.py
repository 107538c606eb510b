"""Managed (lifecycle) node base shared by the simulator, the controller and the planner.

The nodes are ``rclpy.lifecycle.LifecycleNode`` s (REP 2002 state machine, the standard
``~/change_state`` / ``~/get_state`` services and ``~/transition_event``):

* **unconfigured**: parameters declared and checked, heartbeat on /diagnostics, nothing
  else;
* **configure** (:meth:`configure`): builds the core model and law, the planner or the
  plant, and creates the node's publishers, subscriptions and timers;
* **activate** (:meth:`activate`): starts answering (the controller its samples, the
  planner its apexes, the simulator steps);
* **deactivate** (:meth:`deactivate`): the controller sends the safe command, the
  simulator holds the safe command and stops stepping, the planner stops planning;
* **cleanup** / **shutdown**: the entities are destroyed.

``autostart`` (default true) runs configure and activate in the constructor, so ``ros2
run mdslip_ros <node>`` stays one command and a refused configuration (e.g. an
unreachable target apex) raises ``ValueError`` there, as before.  The launch file
sets ``autostart: false`` and drives the transitions with launch_ros's lifecycle
support.

Every entity of the data path is created through :meth:`publisher` /
:meth:`subscription`: QoS comes from the topic contract (:mod:`mdslip_ros.topics`),
is overridable with ``QoSOverridingOptions`` (read-only parameters
``qos_overrides.<topic>.<publisher|subscription>.<history|depth|reliability>``), and an
incompatible QoS offer or request is reported on /diagnostics (``incompatible_qos``).
"""
from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.qos_overriding_options import QoSOverridingOptions

from . import topics
from .diagnostics import ERROR, OK, WARN, Diagnostics
from .params import MANAGED, declare

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class ManagedNode(LifecycleNode):
    """Lifecycle node with declared ``SPECS``, diagnostics and QoS-overridable entities.

    Subclasses implement :meth:`configure` (raise ValueError to refuse), and optionally
    :meth:`activate`, :meth:`deactivate` and :meth:`health`."""

    SPECS: tuple = ()

    def __init__(self, name: str, *, defaults: dict | None = None, **kwargs):
        super().__init__(name, **kwargs)
        self.cfg = declare(self, self.SPECS + MANAGED, defaults)
        self.active = False
        self.config_error = ""
        self._entities = []
        self.diag = Diagnostics(self, period=self.cfg["diagnostic_period"],
                                stamp=self.diagnostics_stamp, health=self.health,
                                state=self.lifecycle_state)
        if self.cfg["autostart"]:
            self.start()

    # -- lifecycle ---------------------------------------------------------------------------
    def lifecycle_state(self) -> str:
        return self._state_machine.current_state[1]

    def start(self):
        """configure + activate; ValueError naming the reason if either is refused."""
        if self.trigger_configure() != SUCCESS:
            raise ValueError(self.config_error or f"{self.get_name()}: configure failed")
        if self.trigger_activate() != SUCCESS:
            raise ValueError(f"{self.get_name()}: activate failed")

    def _LifecycleNodeMixin__change_state(self, transition_id: int):
        """rclpy's transition with rclcpp's answer to an invalid one: a transition the
        current state does not offer (configure or activate on an active node, say) fails
        (``success=false`` on ``change_state``, FAILURE from ``trigger_*``), reported, and
        the node stays in its state (rclpy would raise RCLError and kill the process)."""
        offered = {t[0] for t in self._state_machine.available_transitions}
        if transition_id not in offered:
            state = self.lifecycle_state()
            self.diag.report("lifecycle", WARN, f"transition {transition_id} is not available "
                             f"in state '{state}'; refused, the node stays {state}",
                             transition_id=transition_id, state=state)
            return FAILURE
        return LifecycleNode._LifecycleNodeMixin__change_state(self, transition_id)

    def on_configure(self, state) -> TransitionCallbackReturn:
        try:
            self.configure()
        except ValueError as e:
            self.config_error = str(e)
            self.diag.report("lifecycle", ERROR, f"configure refused: {e}")
            self._destroy_entities()
            return FAILURE
        self.config_error = ""
        self.diag.report("lifecycle", OK, "configured", log=False)
        return SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        self.active = True
        self.activate()
        self.diag.report("lifecycle", OK, "active", log=False)
        return SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self.active = False
        self.deactivate()
        self.diag.report("lifecycle", OK, "inactive", log=False)
        return SUCCESS

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self._destroy_entities()
        return SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        if self.active:
            self.active = False
            self.deactivate()
        self._destroy_entities()
        return SUCCESS

    def on_error(self, state) -> TransitionCallbackReturn:
        self.active = False
        self._destroy_entities()
        return SUCCESS

    # -- hooks -------------------------------------------------------------------------------
    def configure(self):
        """Build the model/law/plant and the entities (raise ValueError to refuse)."""

    def activate(self):
        """Start answering."""

    def deactivate(self):
        """Stop answering (safe outputs)."""

    def health(self) -> dict:
        """Key/values of the node's heartbeat."""
        return {}

    def diagnostics_stamp(self):
        return self.get_clock().now().to_msg()

    # -- entities ----------------------------------------------------------------------------
    def publisher(self, topic: str, msg_type=None):
        pub = self.create_publisher(
            msg_type or topics.TYPES[topic], topic, topics.qos(topic),
            qos_overriding_options=QoSOverridingOptions.with_default_policies(),
            event_callbacks=PublisherEventCallbacks(
                incompatible_qos=self.diag.incompatible_qos(topic, "publisher")))
        self._entities.append(pub)
        return pub

    @staticmethod
    def raw_publish(pub):
        """A function publishing serialized bytes on ``pub`` without rclpy's per-call checks
        (the per-sample path); falls back to ``pub.publish`` on an rclpy without it."""
        impl = getattr(pub, "_Publisher__publisher", None)
        return getattr(impl, "publish_raw", None) or pub.publish

    def subscription(self, topic: str, callback, raw: bool = False, msg_type=None, qos=None,
                     report_incompatible: bool = True):
        """Subscription with the contract QoS (overridable), or ``qos`` as given (then not
        overridable: a second subscription on a topic cannot declare the same overrides)."""
        events = SubscriptionEventCallbacks(
            incompatible_qos=self.diag.incompatible_qos(topic, "subscription")
            if report_incompatible else (lambda info: None))
        sub = self.create_subscription(
            msg_type or topics.TYPES[topic], topic, callback, qos or topics.qos(topic),
            raw=raw, qos_overriding_options=(
                None if qos else QoSOverridingOptions.with_default_policies()),
            event_callbacks=events)
        self._entities.append(sub)
        return sub

    def estop_subscriptions(self, callback):
        """``hopper/estop`` from any publisher: a latched (TRANSIENT_LOCAL) subscription gets
        a press made before this node started, a VOLATILE one a plain ``ros2 topic pub``
        (a transient-local reader cannot match a volatile writer; that expected mismatch is
        not reported)."""
        self.subscription(topics.ESTOP, callback, report_incompatible=False)
        self.subscription(topics.ESTOP, callback, qos=topics.volatile(topics.ESTOP))

    def timer(self, period: float, callback, clock):
        t = self.create_timer(period, callback, clock=clock)
        self._entities.append(t)
        return t

    def service(self, srv_type, name: str, callback):
        s = self.create_service(srv_type, name, callback)
        self._entities.append(s)
        return s

    def _destroy_entities(self):
        from rclpy.publisher import Publisher
        from rclpy.service import Service
        from rclpy.subscription import Subscription
        from rclpy.timer import Timer
        for e in reversed(self._entities):
            if isinstance(e, Publisher):
                self.destroy_publisher(e)
            elif isinstance(e, Subscription):
                self.destroy_subscription(e)
            elif isinstance(e, Timer):
                self.destroy_timer(e)
            elif isinstance(e, Service):
                self.destroy_service(e)
        self._entities = []

    def destroy_node(self):
        self.active = False  # callbacks already queued in the executor do nothing now
        self.diag.destroy()
        return super().destroy_node()
