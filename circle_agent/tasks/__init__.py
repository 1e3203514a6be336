"""The task seam: ``registry.make_task(cfg)`` builds the configured task (``base.Task``);
the TurtleBot circle (``turtlebot/``) and the mazes (``maze/``) implement it."""
