"""Pictures of a run: the liquid's surface from its particles (surface.py), frames drawn with
Mitsuba 3 (picture.py), movies and contact sheets (media.py), `meniscus render` (pipeline.py)."""
