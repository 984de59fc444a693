"""The therapist's dashboard: the web app over a running session (:mod:`cogait.runtime.host`) and its page."""
