"""The console: ``marmotte serve`` (Foxglove WebSocket player and web page) and its connection cap; imports shared, outputs."""
