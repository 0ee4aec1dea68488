"""Device drivers: the robot's only contact with the world, each picked by URL."""
