<mujoco model="go1">
  <compiler angle="radian" inertiafromgeom="false"/>

  <option timestep="0.005"/>

  <size nkey="1"/>

  <worldbody>
    <body name="trunk">
      <inertial pos="0.0208662 0.00185967 -0.000469179" quat="-0.00327943 0.705368 0.000235397 0.708834" mass="5.56108" diaginertia="0.0774341 0.0680042 0.0181501"/>
      <joint name="floating_base" type="free"/>
      <geom name="trunk_visual0" size="0.1881 0.04675 0.057" type="box" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
      <geom name="trunk_visual1" size="0.035 0.01" pos="0.11215 -0.04675 0" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
      <geom name="trunk_visual2" size="0.035 0.01" pos="0.11215 0.04675 0" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
      <geom name="trunk_visual3" size="0.035 0.01" pos="-0.11215 -0.04675 0" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
      <geom name="trunk_visual4" size="0.035 0.01" pos="-0.11215 0.04675 0" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
      <site name="imu" size="0.01" pos="-0.01592 -0.06659 -0.00617" group="5" rgba="1 0 0 1"/>
      <body name="FR_hip" pos="0.1881 -0.04675 0">
        <inertial pos="-0.0049166 0.00762615 -8.865e-05" quat="0.507341 0.514169 0.495027 0.482891" mass="0.68" diaginertia="0.000734064 0.000468438 0.000398719"/>
        <joint name="FR_hip_joint" range="-0.863 0.863" armature="0.005" damping="0.5" axis="1 0 0" limited="true"/>
        <geom name="FR_hip_visual0" size="0.046 0.02" pos="0 -0.08 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
        <geom name="FR_hip_visual1" size="0.035 0.01" pos="0 0.00015 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
        <body name="FR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.00304722 0.019315 -0.0305004" quat="0.65243 -0.0272314 0.0775125 0.753382" mass="1.009" diaginertia="0.00478717 0.00460903 0.000709268"/>
          <joint name="FR_thigh_joint" range="-0.686 4.501" armature="0.005" damping="0.5" axis="0 1 0" limited="true"/>
          <geom name="FR_thigh_visual0" size="0.1065 0.01225 0.017" pos="0 0 -0.1065" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
          <geom name="FR_thigh_visual1" size="0.035 0.01" pos="0 0.03235 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862 0.000976676 -0.146197" quat="0.691246 0.00357491 0.0051114 0.722592" mass="0.195862" diaginertia="0.00149767 0.00148468 3.58428e-05"/>
            <joint name="FR_calf_joint" range="-2.818 -0.888" armature="0.005" damping="0.5" axis="0 1 0" limited="true"/>
            <geom name="FR_calf_visual0" size="0.1065 0.008 0.008" pos="0 0 -0.1065" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
            <geom name="FR_calf_visual1" size="0.02" pos="0 0 -0.213" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
            <geom name="FR_foot" size="0.02" pos="0 0 -0.213" conaffinity="0" group="3" rgba="0.1 0.1 0.1 1"/>
            <site name="FR_foot_site" size="0.01" pos="0 0 -0.213" group="5" rgba="1 0 0 1"/>
          </body>
        </body>
      </body>
      <body name="FL_hip" pos="0.1881 0.04675 0">
        <inertial pos="-0.0049166 -0.00762615 -8.865e-05" quat="0.482891 0.495027 0.514169 0.507341" mass="0.68" diaginertia="0.000734064 0.000468438 0.000398719"/>
        <joint name="FL_hip_joint" range="-0.863 0.863" armature="0.005" damping="0.5" axis="1 0 0" limited="true"/>
        <geom name="FL_hip_visual0" size="0.046 0.02" pos="0 0.08 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
        <geom name="FL_hip_visual1" size="0.035 0.01" pos="0 -0.00015 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <inertial pos="-0.00304722 -0.019315 -0.0305004" quat="0.753382 0.0775125 -0.0272314 0.65243" mass="1.009" diaginertia="0.00478717 0.00460903 0.000709268"/>
          <joint name="FL_thigh_joint" range="-0.686 4.501" armature="0.005" damping="0.5" axis="0 1 0" limited="true"/>
          <geom name="FL_thigh_visual0" size="0.1065 0.01225 0.017" pos="0 0 -0.1065" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
          <geom name="FL_thigh_visual1" size="0.035 0.01" pos="0 -0.03235 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862 0.000976676 -0.146197" quat="0.691246 0.00357491 0.0051114 0.722592" mass="0.195862" diaginertia="0.00149767 0.00148468 3.58428e-05"/>
            <joint name="FL_calf_joint" range="-2.818 -0.888" armature="0.005" damping="0.5" axis="0 1 0" limited="true"/>
            <geom name="FL_calf_visual0" size="0.1065 0.008 0.008" pos="0 0 -0.1065" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
            <geom name="FL_calf_visual1" size="0.02" pos="0 0 -0.213" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
            <geom name="FL_foot" size="0.02" pos="0 0 -0.213" conaffinity="0" group="3" rgba="0.1 0.1 0.1 1"/>
            <site name="FL_foot_site" size="0.01" pos="0 0 -0.213" group="5" rgba="1 0 0 1"/>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.1881 -0.04675 0">
        <inertial pos="0.0049166 0.00762615 -8.865e-05" quat="0.495027 0.482891 0.507341 0.514169" mass="0.68" diaginertia="0.000734064 0.000468438 0.000398719"/>
        <joint name="RR_hip_joint" range="-0.863 0.863" armature="0.005" damping="0.5" axis="1 0 0" limited="true"/>
        <geom name="RR_hip_visual0" size="0.046 0.02" pos="0 -0.08 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
        <geom name="RR_hip_visual1" size="0.035 0.01" pos="0 0.00015 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
        <body name="RR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.00304722 0.019315 -0.0305004" quat="0.65243 -0.0272314 0.0775125 0.753382" mass="1.009" diaginertia="0.00478717 0.00460903 0.000709268"/>
          <joint name="RR_thigh_joint" range="-0.686 4.501" armature="0.005" damping="0.5" axis="0 1 0" limited="true"/>
          <geom name="RR_thigh_visual0" size="0.1065 0.01225 0.017" pos="0 0 -0.1065" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
          <geom name="RR_thigh_visual1" size="0.035 0.01" pos="0 0.03235 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862 0.000976676 -0.146197" quat="0.691246 0.00357491 0.0051114 0.722592" mass="0.195862" diaginertia="0.00149767 0.00148468 3.58428e-05"/>
            <joint name="RR_calf_joint" range="-2.818 -0.888" armature="0.005" damping="0.5" axis="0 1 0" limited="true"/>
            <geom name="RR_calf_visual0" size="0.1065 0.008 0.008" pos="0 0 -0.1065" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
            <geom name="RR_calf_visual1" size="0.02" pos="0 0 -0.213" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
            <geom name="RR_foot" size="0.02" pos="0 0 -0.213" conaffinity="0" group="3" rgba="0.1 0.1 0.1 1"/>
            <site name="RR_foot_site" size="0.01" pos="0 0 -0.213" group="5" rgba="1 0 0 1"/>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.1881 0.04675 0">
        <inertial pos="0.0049166 -0.00762615 -8.865e-05" quat="0.514169 0.507341 0.482891 0.495027" mass="0.68" diaginertia="0.000734064 0.000468438 0.000398719"/>
        <joint name="RL_hip_joint" range="-0.863 0.863" armature="0.005" damping="0.5" axis="1 0 0" limited="true"/>
        <geom name="RL_hip_visual0" size="0.046 0.02" pos="0 0.08 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
        <geom name="RL_hip_visual1" size="0.035 0.01" pos="0 -0.00015 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
        <body name="RL_thigh" pos="0 0.08 0">
          <inertial pos="-0.00304722 -0.019315 -0.0305004" quat="0.753382 0.0775125 -0.0272314 0.65243" mass="1.009" diaginertia="0.00478717 0.00460903 0.000709268"/>
          <joint name="RL_thigh_joint" range="-0.686 4.501" armature="0.005" damping="0.5" axis="0 1 0" limited="true"/>
          <geom name="RL_thigh_visual0" size="0.1065 0.01225 0.017" pos="0 0 -0.1065" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
          <geom name="RL_thigh_visual1" size="0.035 0.01" pos="0 -0.03235 0" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862 0.000976676 -0.146197" quat="0.691246 0.00357491 0.0051114 0.722592" mass="0.195862" diaginertia="0.00149767 0.00148468 3.58428e-05"/>
            <joint name="RL_calf_joint" range="-2.818 -0.888" armature="0.005" damping="0.5" axis="0 1 0" limited="true"/>
            <geom name="RL_calf_visual0" size="0.1065 0.008 0.008" pos="0 0 -0.1065" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
            <geom name="RL_calf_visual1" size="0.02" pos="0 0 -0.213" contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1"/>
            <geom name="RL_foot" size="0.02" pos="0 0 -0.213" conaffinity="0" group="3" rgba="0.1 0.1 0.1 1"/>
            <site name="RL_foot_site" size="0.01" pos="0 0 -0.213" group="5" rgba="1 0 0 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="FR_hip_joint" joint="FR_hip_joint" ctrlrange="-23.7 23.7" ctrllimited="true"/>
    <general name="FR_thigh_joint" joint="FR_thigh_joint" ctrlrange="-23.7 23.7" ctrllimited="true"/>
    <general name="FR_calf_joint" joint="FR_calf_joint" ctrlrange="-35.55 35.55" ctrllimited="true"/>
    <general name="FL_hip_joint" joint="FL_hip_joint" ctrlrange="-23.7 23.7" ctrllimited="true"/>
    <general name="FL_thigh_joint" joint="FL_thigh_joint" ctrlrange="-23.7 23.7" ctrllimited="true"/>
    <general name="FL_calf_joint" joint="FL_calf_joint" ctrlrange="-35.55 35.55" ctrllimited="true"/>
    <general name="RR_hip_joint" joint="RR_hip_joint" ctrlrange="-23.7 23.7" ctrllimited="true"/>
    <general name="RR_thigh_joint" joint="RR_thigh_joint" ctrlrange="-23.7 23.7" ctrllimited="true"/>
    <general name="RR_calf_joint" joint="RR_calf_joint" ctrlrange="-35.55 35.55" ctrllimited="true"/>
    <general name="RL_hip_joint" joint="RL_hip_joint" ctrlrange="-23.7 23.7" ctrllimited="true"/>
    <general name="RL_thigh_joint" joint="RL_thigh_joint" ctrlrange="-23.7 23.7" ctrllimited="true"/>
    <general name="RL_calf_joint" joint="RL_calf_joint" ctrlrange="-35.55 35.55" ctrllimited="true"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0.3318 1 0 0 0 -0.1 0.8 -1.5 0.1 0.8 -1.5 -0.1 1 -1.5 0.1 1 -1.5"/>
  </keyframe>
</mujoco>
