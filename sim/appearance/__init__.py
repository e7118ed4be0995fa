"""How a scene looks, apart from its physics: surface patterns (``textures``), the drawn
randomized looks for training vision (``look``, ``draw``), the distractor objects placed on
the table (``distractors``) and a scene rebuilt wearing a look (``dress``).

A look is part of the scene's build: it is compiled into the model through MjSpec, so
applying one is a reload of the same scene (docs/architecture.md, Simulation).
"""
