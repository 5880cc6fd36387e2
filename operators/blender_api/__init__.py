"""Every Blender-version difference of Expressive Speech, as pure functions over bpy data (no operators):
fast shape-key actions, NLA strips, sound strips, scene helpers; tested on bpy 4.5 LTS and 5.2 LTS.

The one place that knows Blender versions; callers import this package (`from . import blender_api as api`).
"""

from .actions import WriteResult, action_fcurves, action_slot, write_action, write_shape_key_action
from .gltf import export_shape_key_clips, read_glb_json
from .nla import (_all_fcurve_collections, animated_paths, animated_shape_keys, assign_active_action,
                  bake_nla_into_slot, bake_nla_to_action, place_nla_strip, remove_nla_strips, retarget_strip)
from .scene import (STILL_FORMATS, VIDEO_FORMATS, add_markers, configure_still_output, configure_video_output,
                    ensure_frame_end, remove_markers, set_playback_sync_audio)
from .sequencer import (_strips, add_sound_strip, remove_sound_strips, sequencer_scene_setup,
                        sound_strip_audio_start, strip_frame_range)
from .versions import (GROUP_NAME, OWNER_PROP, _shape_data_path, _shape_name_from_path, add_shape_key,
                       audio_available, has_slotted_actions, version_at_least)

__all__ = ["GROUP_NAME", "OWNER_PROP", "STILL_FORMATS", "VIDEO_FORMATS", "WriteResult", "action_fcurves",
           "action_slot", "add_markers", "add_shape_key", "add_sound_strip", "animated_paths", "animated_shape_keys",
           "assign_active_action", "audio_available", "bake_nla_into_slot", "bake_nla_to_action",
           "configure_still_output", "configure_video_output", "ensure_frame_end", "export_shape_key_clips",
           "has_slotted_actions", "place_nla_strip", "read_glb_json", "remove_markers", "remove_nla_strips",
           "remove_sound_strips", "retarget_strip", "sequencer_scene_setup",
           "set_playback_sync_audio", "sound_strip_audio_start", "strip_frame_range", "version_at_least",
           "write_action", "write_shape_key_action"]
