# speech: every request and announcement spoken with espeak-ng (baxter_dressing/nodes/speech.py).
speech:
  ros__parameters:
    language: en            # espeak-ng voice: the person's language (en, de, fr, es, ...)
    output: auto            # auto: the audio device if there is one, else WAVs; wav; audio
    output_directory: ''    # where WAVs go; empty: $ROS_HOME/baxter_dressing/speech
    words_per_minute: 150   # slower than espeak-ng's 175, for older listeners
