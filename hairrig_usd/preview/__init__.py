"""A baked secondary-motion preview: built-in head motions and the spring solver (pure numpy;
``hairrig_usd.usd.preview`` reads the rig from USD and writes the animation)."""
