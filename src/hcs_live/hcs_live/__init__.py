"""hcs live view: Foxglove WebSocket bridge and the operator page."""
