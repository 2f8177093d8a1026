<!--
  pendulab rig: a double variable-length pendulum with a counterweight M, a cable over a fixed
  pulley O1 and a moving pulley O2 on a slider, and a crank-slider drive.

  This file is the template at the paper's Fig. 9 parameters (engine_agreement set, Ln = 5 m);
  pendulab.backends.mujoco.rig sets every parameter from a scenario through mujoco.MjSpec.
  `pendulab export-mjcf SCENARIO -o rig.xml` writes the result with what a stand-alone model
  needs: a position servo on the slider (or the crank) and the slide joint limited to the rail,
  and a header that says what pendulab adds when it runs the model (the forcing law, pulley
  friction, the solenoid force), all applied from its control callback.

  Frames: pendulab's model frame has Y down; here world x = model X, world z = -model Y, and the
  rig lies in the plane y = 0. Visual-only parts (frame, rail, pulleys, coils, drive, backdrop)
  sit behind that plane (y > 0) so the coloured markers are never hidden from the camera, which
  looks along +y. The coloured markers (geom group 2, the paper's: green slider, red m1, blue
  m2, yellow M) enclose the bodies (group 1: steel spheres of the masses' mass, tinted with
  their marker's hue below the markers' saturation), which show when the markers are hidden.
  Colours come from pendulab.rig_colors. Nothing collides: the bodies are point masses on
  planar slide joints with explicit inertials (no geom adds mass); the cable and the link are
  tendons.
-->
<mujoco model="pendulab_rig">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="1e-4" integrator="RK4" gravity="0 0 -9.81" solver="Newton"
          iterations="50" tolerance="1e-12">
    <!-- nothing collides; every constraint (cable, rope, crank closure) couples the same
         bodies, so they are one island: discovering it costs ~5 % of a step and changes
         nothing but round-off -->
    <flag contact="disable" island="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960" fovy="45"/>
    <quality shadowsize="0" offsamples="4"/>
    <!-- a dim headlight fills the shadows; the directional "sun" models the bodies -->
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35" specular="0.1 0.1 0.1"/>
    <map znear="0.01" zfar="100"/>
  </visual>

  <asset>
    <!-- a cool grey gradient sky behind a light backdrop board: low saturation, so no marker's
         HSV range is touched; rig.py sets every material colour from pendulab.rig_colors -->
    <texture name="background" type="skybox" builtin="gradient" rgb1="0.36 0.38 0.42"
             rgb2="0.12 0.13 0.15" width="64" height="64"/>
    <texture name="backdrop_grid" type="2d" builtin="checker" rgb1="0.886 0.894 0.91"
             rgb2="0.835 0.843 0.863" width="64" height="64"/>
    <material name="backdrop" texture="backdrop_grid" texrepeat="4 4" texuniform="true"
              specular="0"
              shininess="0" reflectance="0"/>
    <!-- emission 1: markers render in their own colour whatever the lighting (flat hue) -->
    <material name="marker_slider" rgba="0 0.784 0 1" emission="1" specular="0" shininess="0"/>
    <material name="marker_m1" rgba="0.863 0.118 0.118 1" emission="1" specular="0"
              shininess="0"/>
    <material name="marker_m2" rgba="0.118 0.235 0.902 1" emission="1" specular="0"
              shininess="0"/>
    <material name="marker_M" rgba="0.95 0.8 0.1 1" emission="1" specular="0" shininess="0"/>
    <!-- the masses' bodies: steel tinted with their marker's hue, below the markers' HSV
         saturation so the tracker never takes a body for a marker -->
    <material name="bob_slider" rgba="0.5 0.7 0.5 1" specular="0.8" shininess="0.8"/>
    <material name="bob_m1" rgba="0.7 0.5 0.5 1" specular="0.8" shininess="0.8"/>
    <material name="bob_m2" rgba="0.5 0.55 0.75 1" specular="0.8" shininess="0.8"/>
    <material name="bob_M" rgba="0.72 0.7 0.52 1" specular="0.8" shininess="0.8"/>
    <material name="steel" rgba="0.667 0.682 0.714 1" specular="0.8" shininess="0.8"/>
    <material name="frame" rgba="0.251 0.267 0.298 1" specular="0.3" shininess="0.4"/>
    <material name="copper" rgba="0.722 0.451 0.2 1" specular="0.6" shininess="0.6"/>
    <material name="drive" rgba="0.2 0.2 0.22 1" specular="0.3" shininess="0.4"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <site group="3" size="0.004" rgba="1 1 1 0.5"/>
    <default class="point_mass">
      <!-- translation only: any positive inertia is exact, rotation has no joint -->
      <joint type="slide" damping="0" armature="0" limited="false"/>
    </default>
    <default class="drive">
      <geom material="drive" group="1"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="0 -5 5" dir="0.35 0.8 -0.5"
           diffuse="0.6 0.6 0.6" specular="0.4 0.4 0.4" castshadow="false"/>
    <!-- cameras (rig.py frames them from the scenario):
         front    perpendicular to the rig plane (pure pinhole, no perspective tilt): the whole
                  rig over the whole run; its calibration is written with the markers
         wide     three-quarter view of the whole rig from the front left, from above
         pendulum perpendicular close-up of the slider's stroke and the pendulum's reach
         coils    perpendicular close-up of the counterweight M in its coils
         in a wide frame, front leaves the right part to the close-ups pendulum and coils -->
    <camera name="front" pos="-0.25 -2.2 -0.6" xyaxes="1 0 0 0 0 1" fovy="45"/>
    <camera name="wide" pos="-0.5 -4.5 -1.5" xyaxes="1 0 0 0 0 1" fovy="45"/>
    <camera name="pendulum" pos="0 -2 -0.6" xyaxes="1 0 0 0 0 1" fovy="45"/>
    <camera name="coils" pos="-1 -0.5 -3.5" xyaxes="1 0 0 0 0 1" fovy="45"/>

    <!-- the backdrop board behind everything (rig.py sizes it to the frame) -->
    <geom name="backdrop" type="plane" pos="-0.4 0.3 -1.8" euler="1.5707963 0 0"
          size="2 2 0.1" material="backdrop"/>
    <geom name="floor_slab" type="box" pos="-0.4 0.1 -3.9" size="1 0.12 0.02"
          material="frame"/>
    <!-- the stand: top beam and two posts -->
    <geom name="frame_beam" type="box" pos="-0.4 0.1 0.06" size="0.9 0.02 0.02"
          material="frame"/>
    <geom name="frame_post_left" type="box" pos="-1.3 0.1 -0.8" size="0.02 0.02 0.88"
          material="frame"/>
    <geom name="frame_post_right" type="box" pos="0.5 0.1 -0.8" size="0.02 0.02 0.88"
          material="frame"/>
    <!-- the slider rail on the slider line (model Y = 0) -->
    <geom name="slider_rail" type="box" pos="0 0.06 0.02" size="0.35 0.012 0.008"
          material="steel"/>

    <!-- fixed pulley O1 at model (-s, 0): a zero-radius sheave for the cable -->
    <site name="O1" pos="-1 0 0"/>
    <geom name="pulley_O1" type="cylinder" pos="-1 0.03 0" euler="1.5707963 0 0"
          size="0.025 0.008" material="steel"/>
    <geom name="pulley_O1_axle" type="cylinder" fromto="-1 0.03 0 -1 0.1 0.06" size="0.005"
          material="frame"/>

    <!-- the solenoid pair around M's line (visual): centre and spacing from [coils] -->
    <geom name="coil_upper" type="cylinder" pos="-1 0.04 -3.4585" size="0.03 0.02"
          material="copper"/>
    <geom name="coil_lower" type="cylinder" pos="-1 0.04 -3.5415" size="0.03 0.02"
          material="copper"/>
    <!-- M's guide: a thin rod on M's line through the coils -->
    <geom name="M_guide" type="cylinder" fromto="-1 0.04 0 -1 0.04 -3.8" size="0.002"
          material="frame"/>

    <!-- the counterweight M (ring-magnet plunger) on a vertical slide under O1 -->
    <body name="M" pos="-1 0 -3.5">
      <joint name="M_z" class="point_mass" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1.135" diaginertia="1e-6 1e-6 1e-6"/>
      <site name="M_site" pos="0 0 0"/>
      <geom name="M_plunger" type="cylinder" size="0.011 0.02" pos="0 0.04 0"
            material="steel"/>
      <geom name="M_bob" type="sphere" size="0.016" pos="0 0 -0.05" material="bob_M"/>
      <geom name="M_hanger" type="cylinder" fromto="0 0 0 0 0 -0.05" size="0.003"
            material="frame"/>
      <geom name="M_marker" type="sphere" size="0.018" pos="0 0 -0.05" material="marker_M"
            group="2"/>
    </body>

    <!-- the slider carrying the moving pulley O2 at model (X0, 0); driven by pendulab -->
    <body name="slider" pos="0 0 0">
      <joint name="slider_x" type="slide" axis="1 0 0" armature="1000" damping="0"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="1e-6 1e-6 1e-6"/>
      <site name="O2" pos="0 0 0"/>
      <site name="slider_pin" pos="0 0.08 0"/>
      <geom name="slider_carriage" type="box" pos="0 0.06 0.02" size="0.04 0.015 0.02"
            material="bob_slider"/>
      <geom name="pulley_O2" type="cylinder" pos="0 0.03 0" euler="1.5707963 0 0"
            size="0.025 0.008" material="steel"/>
      <geom name="pulley_O2_axle" type="cylinder" fromto="0 0.03 0 0 0.06 0.02"
            size="0.005" material="frame"/>
      <geom name="slider_marker" type="sphere" size="0.02" material="marker_slider" group="2"/>
    </body>

    <!-- m1 and m2: point masses on planar (x, z) slide joints -->
    <body name="m1" pos="0 0 0">
      <joint name="m1_x" class="point_mass" axis="1 0 0"/>
      <joint name="m1_z" class="point_mass" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.6" diaginertia="1e-6 1e-6 1e-6"/>
      <site name="m1_site" pos="0 0 0"/>
      <geom name="m1_bob" type="sphere" size="0.023" material="bob_m1"/>
      <geom name="m1_marker" type="sphere" size="0.025" material="marker_m1" group="2"/>
    </body>
    <body name="m2" pos="0 0 0">
      <joint name="m2_x" class="point_mass" axis="1 0 0"/>
      <joint name="m2_z" class="point_mass" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.52" diaginertia="1e-6 1e-6 1e-6"/>
      <site name="m2_site" pos="0 0 0"/>
      <geom name="m2_bob" type="sphere" size="0.023" material="bob_m2"/>
      <geom name="m2_marker" type="sphere" size="0.025" material="marker_m2" group="2"/>
    </body>

    <!-- crank-slider drive (excitation.kind = "crank"), in the plane y = 0.08 behind the rig:
         servo axis at model (x0, y0 - y2), crank a, rod b; the rod tip is pinned to the
         slider by the equality "rod_slider" -->
    <body name="crank" pos="-0.1 0.08 0.0103">
      <joint name="crank_angle" type="hinge" axis="0 1 0" armature="1000" damping="0"/>
      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
      <geom name="servo_hub" class="drive" type="cylinder" euler="1.5707963 0 0"
            size="0.02 0.01"/>
      <geom name="crank_arm" class="drive" type="capsule" fromto="0 0 0 0 0 -0.16"
            size="0.006"/>
      <body name="rod" pos="0 0 -0.16">
        <joint name="rod_pin" type="hinge" axis="0 1 0" damping="0"/>
        <inertial pos="0 0 0" mass="0.02" diaginertia="1e-5 1e-5 1e-5"/>
        <geom name="rod_bar" class="drive" type="capsule" fromto="0 0 0 0.1 0 0.15"
              size="0.004"/>
        <site name="rod_tip" pos="0.1 0 0.15"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- the cable M -> O1 -> O2 -> m1, tension-only: it pulls only at its length Ln -->
    <spatial name="cable" limited="true" range="0 5" width="0.002" rgba="0.078 0.078 0.086 1"
             solreflimit="5e-4 1" solimplimit="0.99 0.9999 0.001">
      <site site="M_site"/>
      <site site="O1"/>
      <site site="O2"/>
      <site site="m1_site"/>
    </spatial>
    <!-- the m1-m2 link: spring k and damper c in parallel, free length l20 -->
    <spatial name="link" stiffness="80" damping="1" springlength="0.5" width="0.002"
             rgba="0.2 0.2 0.2 1">
      <site site="m1_site"/>
      <site site="m2_site"/>
    </spatial>
  </tendon>

  <equality>
    <connect name="rod_slider" site1="rod_tip" site2="slider_pin"
             solref="5e-4 1" solimp="0.99 0.9999 0.001"/>
  </equality>
</mujoco>
