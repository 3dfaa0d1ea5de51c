"""The camera's world: scene input (:mod:`.scene`), the pool renderer (:mod:`.render`), the
closed-loop runner of the OpenMV scripts (:mod:`.runner`) and the statistical camera model
for campaigns (:mod:`.model`, its table measured by :mod:`bench.camera`)."""
