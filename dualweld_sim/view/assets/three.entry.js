export {
  WebGLRenderer, Scene, PerspectiveCamera, Group, Object3D, Mesh, BufferGeometry, BufferAttribute,
  MeshPhongMaterial, MeshBasicMaterial, HemisphereLight, DirectionalLight, AmbientLight, Color,
  Vector2, Vector3, Quaternion, Matrix4, BoxGeometry, SphereGeometry, CylinderGeometry,
  CapsuleGeometry, PlaneGeometry, GridHelper, Raycaster, Points, PointsMaterial, LineSegments,
  LineBasicMaterial, DoubleSide, FrontSide, Fog, SRGBColorSpace, AxesHelper
} from 'three';
export { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
