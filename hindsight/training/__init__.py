"""The training schedule and the parts it calls: building a run (parts, defaults), the
off- and on-policy schedules, collecting episodes (rollout, actor process),
the checks on its values (guards) and stopping on a signal."""
