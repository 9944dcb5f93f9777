skill: unscrew
description: café latin-1
