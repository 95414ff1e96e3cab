# Deliberately broken: a negative touchdown threshold must be refused at start-up.
segmenter:
  ros__parameters:
    touchdown: -5.0  # N
