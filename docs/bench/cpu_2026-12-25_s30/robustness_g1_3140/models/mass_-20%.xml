<mujoco model="g1">
  <compiler angle="radian" inertiafromgeom="false"/>

  <option timestep="0.005"/>

  <size nkey="1"/>

  <worldbody>
    <body name="pelvis">
      <inertial pos="0 0 -0.0760301" quat="1 0 -0.000398273 0" mass="3.0512" diaginertia="0.00844392 0.00745182 0.0063348"/>
      <joint name="floating_base" type="free"/>
      <geom name="pelvis_visual0" size="0.05 0.085 0.055" pos="0 0 -0.055" type="box" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
      <site name="imu" size="0.01" pos="0.04525 0 -0.08339" group="5" rgba="1 0 0 1"/>
      <body name="left_hip_pitch_link" pos="0 0.064452 -0.1027">
        <inertial pos="0.002741 0.047791 -0.02606" quat="0.954862 0.293964 0.0302556 0.0301222" mass="1.08" diaginertia="0.00145214 0.00122738 0.000929696"/>
        <joint name="left_hip_pitch_joint" range="-2.5307 2.8798" armature="0.0101775" axis="0 1 0" limited="true"/>
        <geom name="left_hip_pitch_link_visual0" size="0.03 0.0301335" pos="0 0.026 -0.0152325" quat="0.497242 -0.867612 0 0" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <body name="left_hip_roll_link" pos="0 0.052 -0.030465" quat="0.996179 0 -0.0873386 0">
          <inertial pos="0.029812 -0.001045 -0.087934" quat="0.977808 -1.97102e-05 0.205576 -0.0403793" mass="1.216" diaginertia="0.00203989 0.00192935 0.00119004"/>
          <joint name="left_hip_roll_joint" range="-0.5236 2.9671" armature="0.0251019" axis="1 0 0" limited="true"/>
          <geom name="left_hip_roll_link_visual0" size="0.03 0.0633064" pos="0.0125005 0 -0.06206" quat="0.0992197 0 0.995066 0" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
          <body name="left_hip_yaw_link" pos="0.025001 0 -0.12412">
            <inertial pos="-0.057709 -0.010981 -0.15078" quat="0.600598 0.15832 0.223482 0.751181" mass="1.3616" diaginertia="0.00620933 0.0057406 0.00128111"/>
            <joint name="left_hip_yaw_joint" range="-2.7576 2.7576" armature="0.0101775" limited="true"/>
            <geom name="left_hip_yaw_link_visual0" size="0.03 0.0969288" pos="-0.0391365 0.00107445 -0.08867" quat="0.206403 -0.0268526 -0.978099 0" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
            <body name="left_knee_link" pos="-0.078273 0.0021489 -0.17734" quat="0.996179 0 0.0873386 0">
              <inertial pos="0.005457 0.003964 -0.12074" quat="0.923418 -0.0327699 0.0158246 0.382067" mass="1.5456" diaginertia="0.00910432 0.00902224 0.00117166"/>
              <joint name="left_knee_joint" range="-0.087267 2.8798" armature="0.0251019" axis="0 1 0" limited="true"/>
              <geom name="left_knee_link_visual0" size="0.03 0.150005" pos="0 -4.72225e-05 -0.150005" quat="0.000157403 1 0 0" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
              <body name="left_ankle_pitch_link" pos="0 -9.4445e-05 -0.30001">
                <inertial pos="-0.007269 0 0.011137" quat="0.603053 0.369225 0.369225 0.603053" mass="0.0592" diaginertia="1.512e-05 1.12644e-05 5.5356e-06"/>
                <joint name="left_ankle_pitch_joint" range="-0.87267 0.5236" armature="0.00721945" axis="0 1 0" limited="true"/>
                <body name="left_ankle_roll_link" pos="0 0 -0.017558">
                  <inertial pos="0.026505 0 -0.016425" quat="-0.000481092 0.728482 -0.000618967 0.685065" mass="0.4864" diaginertia="0.00133774 0.00129288 0.000174097"/>
                  <joint name="left_ankle_roll_joint" range="-0.2618 0.2618" armature="0.00721945" axis="1 0 0" limited="true"/>
                  <geom name="left_ankle_roll_link_visual0" size="0.085 0.035 0.008" pos="0.035 0 -0.027" type="box" contype="0" conaffinity="0" group="2" rgba="0.1 0.1 0.1 1"/>
                  <geom name="left_foot_0" size="0.01 0.08" pos="0.035 0.0275 -0.025" quat="0.707107 0 0.707107 0" type="capsule" conaffinity="0" group="3" rgba="0.1 0.1 0.1 1"/>
                  <geom name="left_foot_1" size="0.01 0.08" pos="0.035 -0.0275 -0.025" quat="0.707107 0 0.707107 0" type="capsule" conaffinity="0" group="3" rgba="0.1 0.1 0.1 1"/>
                  <site name="left_foot_site" size="0.01" pos="0.035 0 -0.035" group="5" rgba="1 0 0 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right_hip_pitch_link" pos="0 -0.064452 -0.1027">
        <inertial pos="0.002741 -0.047791 -0.02606" quat="0.954862 -0.293964 0.0302556 -0.0301222" mass="1.08" diaginertia="0.00145214 0.00122738 0.000929696"/>
        <joint name="right_hip_pitch_joint" range="-2.5307 2.8798" armature="0.0101775" axis="0 1 0" limited="true"/>
        <geom name="right_hip_pitch_link_visual0" size="0.03 0.0301335" pos="0 -0.026 -0.0152325" quat="0.497242 0.867612 0 0" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <body name="right_hip_roll_link" pos="0 -0.052 -0.030465" quat="0.996179 0 -0.0873386 0">
          <inertial pos="0.029812 0.001045 -0.087934" quat="0.977808 1.97102e-05 0.205576 0.0403793" mass="1.216" diaginertia="0.00203989 0.00192935 0.00119004"/>
          <joint name="right_hip_roll_joint" range="-2.9671 0.5236" armature="0.0251019" axis="1 0 0" limited="true"/>
          <geom name="right_hip_roll_link_visual0" size="0.03 0.0633064" pos="0.0125005 0 -0.06206" quat="0.0992197 0 0.995066 0" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
          <body name="right_hip_yaw_link" pos="0.025001 0 -0.12412">
            <inertial pos="-0.057709 0.010981 -0.15078" quat="0.751181 0.223482 0.15832 0.600598" mass="1.3616" diaginertia="0.00620933 0.0057406 0.00128111"/>
            <joint name="right_hip_yaw_joint" range="-2.7576 2.7576" armature="0.0101775" limited="true"/>
            <geom name="right_hip_yaw_link_visual0" size="0.03 0.0969288" pos="-0.0391365 -0.00107445 -0.08867" quat="0.206403 0.0268526 -0.978099 0" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
            <body name="right_knee_link" pos="-0.078273 -0.0021489 -0.17734" quat="0.996179 0 0.0873386 0">
              <inertial pos="0.005457 -0.003964 -0.12074" quat="0.923439 0.0345276 0.0116333 -0.382012" mass="1.5456" diaginertia="0.0090992 0.00902744 0.00117162"/>
              <joint name="right_knee_joint" range="-0.087267 2.8798" armature="0.0251019" axis="0 1 0" limited="true"/>
              <geom name="right_knee_link_visual0" size="0.03 0.150005" pos="0 4.72225e-05 -0.150005" quat="0.000157403 -1 0 0" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
              <body name="right_ankle_pitch_link" pos="0 9.4445e-05 -0.30001">
                <inertial pos="-0.007269 0 0.011137" quat="0.603053 0.369225 0.369225 0.603053" mass="0.0592" diaginertia="1.512e-05 1.12644e-05 5.5356e-06"/>
                <joint name="right_ankle_pitch_joint" range="-0.87267 0.5236" armature="0.00721945" axis="0 1 0" limited="true"/>
                <body name="right_ankle_roll_link" pos="0 0 -0.017558">
                  <inertial pos="0.026505 0 -0.016425" quat="0.000481092 0.728482 0.000618967 0.685065" mass="0.4864" diaginertia="0.00133774 0.00129288 0.000174097"/>
                  <joint name="right_ankle_roll_joint" range="-0.2618 0.2618" armature="0.00721945" axis="1 0 0" limited="true"/>
                  <geom name="right_ankle_roll_link_visual0" size="0.085 0.035 0.008" pos="0.035 0 -0.027" type="box" contype="0" conaffinity="0" group="2" rgba="0.1 0.1 0.1 1"/>
                  <geom name="right_foot_0" size="0.01 0.08" pos="0.035 0.0275 -0.025" quat="0.707107 0 0.707107 0" type="capsule" conaffinity="0" group="3" rgba="0.1 0.1 0.1 1"/>
                  <geom name="right_foot_1" size="0.01 0.08" pos="0.035 -0.0275 -0.025" quat="0.707107 0 0.707107 0" type="capsule" conaffinity="0" group="3" rgba="0.1 0.1 0.1 1"/>
                  <site name="right_foot_site" size="0.01" pos="0.035 0 -0.035" group="5" rgba="1 0 0 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="waist_yaw_link">
        <inertial pos="0.0172628 0.000180973 0.176147" quat="0.994102 -0.00186737 -0.10843 -7.77821e-05" mass="12.1241" diaginertia="0.401986 0.237386 0.203106"/>
        <joint name="waist_yaw_joint" range="-2.618 2.618" armature="0.0101775" limited="true"/>
        <geom name="waist_yaw_link_visual0" size="0.06 0.09 0.17" pos="-0.0039635 0 0.174" type="box" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual1" size="0.03 0.05" pos="0.0010365 0 0.374" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual2" size="0.07" pos="0.0060365 0 0.464" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual3" size="0.03 0.025" pos="7.72569e-07 0.141427 0.293195" quat="0.700213 0.0985001 0.700232 0.0983605" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual4" size="0.03 0.0202194" pos="-3.41303e-06 0.12039 0.290371" quat="0.682018 -0.731335 8.87964e-05 -4.52409e-05" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual5" size="0.03 0.015" pos="-0.0039998 0.154417 0.237454" quat="0.997187 0.0749596 2.02164e-05 -9.7585e-05" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual6" size="0.03 0.0516942" pos="-3.34951e-07 0.151359 0.238408" quat="0.105032 -0.994469 9.81508e-05 1.7261e-05" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual7" size="0.03 0.0410251" pos="0.00788942 0.168176 0.148047" quat="0.096339 0.00734055 0.992522 0.0745994" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual8" size="0.03 0.0502582" pos="0.0429429 0.181441 0.0665802" quat="0.281898 0.00864808 0.956233 0.077958" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual9" size="0.03 0.019" pos="0.081916 0.190912 0.0102039" quat="0.3282 0.0247647 0.941629 0.0707507" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual10" size="0.03 0.023" pos="0.108023 0.195825 -0.0223275" quat="0.3282 0.0247647 0.941629 0.0707507" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual11" size="0.03 0.0208041" pos="0.135218 0.202426 -0.0559902" quat="0.332442 -0.0209534 0.938319 0.0927408" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual12" size="0.03 0.025" pos="7.72569e-07 -0.141417 0.293195" quat="0.700213 -0.0985001 0.700232 -0.0983605" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual13" size="0.03 0.0202194" pos="-3.41303e-06 -0.12038 0.290371" quat="0.682018 0.731335 8.87964e-05 4.52409e-05" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual14" size="0.03 0.015" pos="-0.0039998 -0.154407 0.237454" quat="0.997187 -0.0749596 2.02164e-05 9.7585e-05" type="cylinder" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual15" size="0.03 0.0516942" pos="-3.34951e-07 -0.151349 0.238408" quat="0.105032 0.994469 9.81508e-05 -1.7261e-05" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual16" size="0.03 0.0410251" pos="0.00788942 -0.168166 0.148047" quat="0.096339 -0.00734055 0.992522 -0.0745994" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual17" size="0.03 0.0502582" pos="0.0429429 -0.181431 0.0665802" quat="0.281898 -0.00864808 0.956233 -0.077958" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual18" size="0.03 0.019" pos="0.081916 -0.190902 0.0102039" quat="0.3282 -0.0247647 0.941629 -0.0707507" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual19" size="0.03 0.023" pos="0.108023 -0.195815 -0.0223275" quat="0.3282 -0.0247647 0.941629 -0.0707507" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
        <geom name="waist_yaw_link_visual20" size="0.03 0.0208041" pos="0.135218 -0.202416 -0.0559902" quat="0.332442 0.0209534 0.938319 -0.0927408" type="capsule" contype="0" conaffinity="0" group="2" rgba="0.7 0.7 0.72 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="left_hip_pitch_joint" joint="left_hip_pitch_joint" ctrlrange="-88 88" ctrllimited="true"/>
    <general name="left_hip_roll_joint" joint="left_hip_roll_joint" ctrlrange="-139 139" ctrllimited="true"/>
    <general name="left_hip_yaw_joint" joint="left_hip_yaw_joint" ctrlrange="-88 88" ctrllimited="true"/>
    <general name="left_knee_joint" joint="left_knee_joint" ctrlrange="-139 139" ctrllimited="true"/>
    <general name="left_ankle_pitch_joint" joint="left_ankle_pitch_joint" ctrlrange="-35 35" ctrllimited="true"/>
    <general name="left_ankle_roll_joint" joint="left_ankle_roll_joint" ctrlrange="-35 35" ctrllimited="true"/>
    <general name="right_hip_pitch_joint" joint="right_hip_pitch_joint" ctrlrange="-88 88" ctrllimited="true"/>
    <general name="right_hip_roll_joint" joint="right_hip_roll_joint" ctrlrange="-139 139" ctrllimited="true"/>
    <general name="right_hip_yaw_joint" joint="right_hip_yaw_joint" ctrlrange="-88 88" ctrllimited="true"/>
    <general name="right_knee_joint" joint="right_knee_joint" ctrlrange="-139 139" ctrllimited="true"/>
    <general name="right_ankle_pitch_joint" joint="right_ankle_pitch_joint" ctrlrange="-35 35" ctrllimited="true"/>
    <general name="right_ankle_roll_joint" joint="right_ankle_roll_joint" ctrlrange="-35 35" ctrllimited="true"/>
    <general name="waist_yaw_joint" joint="waist_yaw_joint" ctrlrange="-88 88" ctrllimited="true"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0.7942 1 0 0 0 -0.1 0 0 0.3 -0.2 0 -0.1 0 0 0.3 -0.2 0 0"/>
  </keyframe>
</mujoco>
