"""Robot descriptions (URDF): the one place that reads, edits and writes their text.

- reading: :mod:`.tree` (``UrdfDescription`` with its links, joints and geometry, and the
  chain from the root link), :mod:`.read` (``ReadUrdfDescription``,
  ``UrdfDescriptionFromString``), :mod:`.packages` (Drake's ``PackageMap``, ``package://``
  URIs, mesh filenames to absolute paths);
- the XML itself: :mod:`.elements` (the readers, with line numbers or the standard library's;
  the text written; the builders of origins, inertials and fixed joints);
- editing: :mod:`.edit` (welded joints, fixed frames, what Drake's parser ignores, inertia
  text, elements removed or renamed), :mod:`.merge` (an arm's description mounted on a base's),
  :mod:`.wheels` (the one check of a wheel joint, a differential drive's wheels read from their
  joints, wheels split out of a lumped body).

It sits below the kinematics, so every layer can use it; it imports nothing of mm_drake's
above it.
"""
