"""The onboard daemon: links, state machine, and the event loop that runs them."""
