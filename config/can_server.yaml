# The simulation's CAN bus server (python -m hcs_can.sim.server: python-can-remote,
# always bound to 127.0.0.1). Not used on a vessel, where the bus is socketcan (can0).
#
# SCHED_FIFO priority of the server's threads, as the control path (0 = time-shared). It
# carries every frame between the devices and the drivers. The simulated plant (the device
# side) runs SCHED_FIFO 40 (config/plant_sim.yaml): a FIFO server beside a time-shared
# plant starves the plant, and a time-shared server lets a busy machine delay frames past
# the watchdogs (docs/design/scheduling.md).
realtime_priority: 50
# GIL switch interval of the server process (Python's default: 5 ms). The server runs two
# threads per client; a frame whose thread waits for the GIL waits up to this per hop.
gil_switch_interval_s: 0.0002
# The bus python-can-remote's server opens for each connected client: filtered_virtual
# (hcs_can.sim.filtered_virtual) queues a frame only for the clients whose acceptance
# filters take it; python-can's plain `virtual` queues every frame for every client and
# wakes each client's server thread to drop most of them.
bus_interface: filtered_virtual
# Write each frame to the receiving clients' sockets from the thread that read it from
# the sender (hcs_can.sim.direct_delivery) instead of queueing it for the receiver's
# own server thread: one thread hand-off less per frame (docs/design/can-relay-latency.md).
# A receiver that stops reading loses frames (counted in the server log), it never
# blocks the sender. Needs bus_interface filtered_virtual.
direct_delivery: true
