"""The codeless ``HairRigAPI`` schema (``schema.usda`` is the source; ``generatedSchema.usda`` and
``plugInfo.json`` are what USD loads, regenerated with ``python -m pxr.Usd.usdGenSchema schema.usda
.`` and the ``@PLUG_INFO_*@`` placeholders replaced by ``""``, ``"."``, ``"."``)."""
