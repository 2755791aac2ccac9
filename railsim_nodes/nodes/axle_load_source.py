"""axle_load_source: the moving vehicle. Publishes the axle loads of every output step and /clock,
drives the simulated time, holds back while a stage is missing or more than ``window`` steps
behind, and ends the run when every stage has acknowledged the last step.

Topics out: /railsim/axle_loads (AxleLoads), /clock, /railsim/status (RunStatus, latched).
Topic in: /railsim/ack (StepAck).
"""
from __future__ import annotations

import sys
import time

from rosgraph_msgs.msg import Clock as ClockMsg

from railsim_msgs.msg import AxleLoads, RunStatus, StepAck

from rclpy.node import Node
from rclpy.qos import QoSProfile

from .common import (DEFAULT_WINDOW, TOPIC_ACK, TOPIC_AXLE_LOADS, TOPIC_STATUS, Param,
                     control_qos, data_qos, declare, latched_qos, load_scenario_or_raise, run_node,
                     set_time, stamp, steady_clock)

PARAMS = {
    "scenario": Param("default", "scenario YAML file or built-in scenario name", read_only=True),
    "overrides": Param([""], "scenario overrides KEY=VALUE (like railsim batch --set)", ptype="str[]",
                       read_only=True),
    "stages": Param(["rail", "sleepers"], "stages that must acknowledge every step", ptype="str[]",
                    read_only=True),
    "window": Param(DEFAULT_WINDOW, "max. number of steps a stage may lag behind the source", lo=1, hi=1000),
    "stage_timeout": Param(30.0, "s without any sign of a needed stage before the run is aborted", lo=0.5, hi=3600.0),
    "start_timeout": Param(120.0, "s to wait for all stages at start before giving up", lo=0.5, hi=3600.0),
    "rate_factor": Param(0.0, "pace: simulated seconds per wall second (0 = as fast as the stages allow)",
                         lo=0.0, hi=1e6),
}


class AxleLoadSource(Node):
    def __init__(self, name="axle_load_source", overrides=()):
        super().__init__(name, parameter_overrides=list(overrides))
        p = declare(self, PARAMS)
        self.window = p["window"]
        self.rate_factor = p["rate_factor"]
        self.stage_timeout, self.start_timeout = p["stage_timeout"], p["start_timeout"]
        self.add_post_set_parameters_callback(self._on_params)
        sc = load_scenario_or_raise(p["scenario"], [s for s in p["overrides"] if s])
        self.veh = sc.vehicle
        self.dt = sc.output_dt
        self.n_steps = sc.n_output
        self.stages = list(p["stages"])
        depth = max(64, 2 * self.window + 4)
        self.pub = self.create_publisher(AxleLoads, TOPIC_AXLE_LOADS, data_qos(depth))
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", QoSProfile(depth=10))
        self.status_pub = self.create_publisher(RunStatus, TOPIC_STATUS, latched_qos())
        self.create_subscription(StepAck, TOPIC_ACK, self._on_ack, control_qos())
        self.acked = {s: -1 for s in self.stages}
        self.ack_node = {s: "" for s in self.stages}
        self.heard = {s: None for s in self.stages}
        self.published = -1
        self.finished = False
        self.exit_code = 0
        self.t_start = time.monotonic()
        self.t_first = None
        self.waiting_msg = ""
        self.timer = self.create_timer(0.02, self._tick, clock=steady_clock())
        self.get_logger().info(f"scenario {sc.name}: {self.n_steps} steps of {self.dt * 1e3:g} ms, "
                               f"vehicle {self.veh.name} at {self.veh.speed:g} m/s, stages {self.stages}, "
                               f"window {self.window}")
        self._status()

    def _on_params(self, changes):
        for c in changes:
            if c.name == "window":
                self.window = c.value
            elif c.name == "rate_factor":
                self.rate_factor = c.value
            elif c.name == "stage_timeout":
                self.stage_timeout = c.value

    # ------------------------------------------------------------------ acks and flow control
    def _on_ack(self, m: StepAck):
        if m.stage not in self.acked:
            return
        self.heard[m.stage] = time.monotonic()
        if m.step > self.acked[m.stage] or self.ack_node[m.stage] != m.node:
            self.acked[m.stage] = max(self.acked[m.stage], int(m.step))
            self.ack_node[m.stage] = m.node
            self._advance()
            self._status()

    def _missing(self):
        now = time.monotonic()
        return [s for s in self.stages if self.heard[s] is None or now - self.heard[s] > 1.5]

    def _advance(self):
        if self.finished:
            return
        if self.published < 0 and (self._missing() or self.pub.get_subscription_count() == 0):
            return
        while self.published < self.n_steps:
            k = self.published + 1
            lag = k - min(self.acked.values())
            if lag > self.window:
                return
            if self.rate_factor > 0 and self.t_first is not None:
                if (time.monotonic() - self.t_first) * self.rate_factor < k * self.dt:
                    return
            self._publish(k)
        if min(self.acked.values()) >= self.n_steps:
            self.finished = True
            self.get_logger().info(f"run complete: {self.n_steps + 1} steps acknowledged by {self.stages} "
                                   f"in {time.monotonic() - (self.t_first or self.t_start):.2f} s")
            self._status()

    def _publish(self, k):
        t = k * self.dt
        c = ClockMsg()
        set_time(c.clock, t)
        self.clock_pub.publish(c)
        m = AxleLoads()
        stamp(m.header, t)
        m.header.frame_id = "track"
        m.step = k
        m.n_steps = self.n_steps
        m.dt = self.dt
        m.speed = self.veh.speed
        m.position = self.veh.wheel_positions(t).tolist()
        m.wheel_load_left = self.veh.wheel_loads.tolist()
        m.wheel_load_right = self.veh.wheel_loads.tolist()
        self.pub.publish(m)
        if self.t_first is None:
            self.t_first = time.monotonic()
        self.published = k

    def _tick(self):
        if self.finished:
            return
        now = time.monotonic()
        self._advance()
        missing = self._missing()
        if self.published < 0:
            msg = (f"waiting for stages {missing}" if missing else
                   "waiting for a subscriber on " + TOPIC_AXLE_LOADS)
            if now - self.t_start > self.start_timeout:
                return self._abort(f"{msg} for more than start_timeout = {self.start_timeout:g} s")
        else:
            behind = [s for s in self.stages if self.acked[s] < min(self.published, self.n_steps)
                      and self.published - self.acked[s] >= self.window]
            msg = ""
            if missing:
                msg = f"stage(s) {missing} silent (last step {[self.acked[s] for s in missing]}): waiting for a replacement"
                silent = max(now - (self.heard[s] or self.t_start) for s in missing)
                if silent > self.stage_timeout:
                    return self._abort(f"stage(s) {missing} gone for {silent:.1f} s (stage_timeout)")
            elif behind:
                msg = f"held back by {behind}"
        if msg != self.waiting_msg:
            if msg and (missing or self.published < 0):
                self.get_logger().warning(msg)
            elif not msg and self.waiting_msg:
                self.get_logger().info("all stages present, continuing")
            self.waiting_msg = msg
            self._status()

    def _abort(self, why):
        self.get_logger().error(f"aborting the run at step {self.published}: {why}")
        self.finished = True
        self.exit_code = 3
        self._status(aborted=why)

    def _status(self, aborted=None):
        s = RunStatus()
        stamp(s.header, max(self.published, 0) * self.dt)
        s.published_step = self.published
        s.n_steps = self.n_steps
        s.stages = self.stages
        s.acked_step = [int(self.acked[x]) for x in self.stages]
        s.stage_nodes = [self.ack_node[x] for x in self.stages]
        s.waiting = bool(self.waiting_msg)
        s.finished = self.finished and aborted is None
        s.aborted = aborted is not None
        s.message = aborted or self.waiting_msg or ("finished" if self.finished else "running")
        self.status_pub.publish(s)

    def close(self):
        if not self.finished:
            self._status(aborted=f"source stopped at step {self.published}")
        time.sleep(0.2)   # let the last status reach the stages


def main(args=None):
    return run_node(AxleLoadSource, args)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
